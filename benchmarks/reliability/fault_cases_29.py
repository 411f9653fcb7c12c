"""The fault matrix's cases of issue 29 (a hostile round over maps, seeds, stores, signals, the UI).

Each case is what the issue found, provoked through the real command line, and what is true
once it is fixed: a one-line error naming the key or the file's line and column, or the
documented behaviour (see ``docs/reliability.md``). The map cases and the large rooms are
fixed in ``components/`` (the map readers, the env's step), the others in ``pipeline/``.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from benchmarks.reliability.fault_harness import (BATCH, Case, cli, client, evaluate, history_problems, plain, start,
                                                  tiny, wait_for_checkpoint)
from benchmarks.reliability.mlflow_server import free_port, kill_server, start_server

SEED_2_70 = str(2**70)
ROS = "image: {image}\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
#: An 8-bit test image: free floor, an obstacle, unknown grey and a dark pixel.
PIXELS = np.array([[254, 254, 254, 254], [254, 0, 205, 254], [254, 254, 60, 254]], dtype=np.uint8)
#: One-tile pockets: free tile (0, 0) walled off from the room.
POCKET = ".#....\n##....\n......\n"
Command = Callable[[Path], tuple[int, str]]


def files_29(tmp: Path) -> None:
    """The small files the cases read (the large rooms are written by their own cases)."""
    import torch

    (tmp / "heading.txt").write_text("; heading=\u00b2\n...\n.R.\n", encoding="utf-8")
    (tmp / "height.map").write_text("type octile\nheight \u00b2\nwidth 3\nmap\n...\n", encoding="utf-8")
    (tmp / "formfeed.txt").write_text("....\n..\x0c.\n....\n", encoding="utf-8")
    (tmp / "separator.txt").write_text("....\n..\u2028.\n....\n", encoding="utf-8")
    (tmp / "pocket.txt").write_text(POCKET, encoding="utf-8")
    (tmp / "two.pgm").write_bytes(b"P5\n2 2\n255\n" + bytes([254]) * 4)
    (tmp / "huge.yaml").write_text(ROS.format(image="two.pgm", res=10000), encoding="utf-8")
    (tmp / "small.pgm").write_bytes(b"P5\n4 3\n255\n" + PIXELS.tobytes())
    (tmp / "quoted.yaml").write_text(ROS.format(image="small.pgm", res="'0.05'"), encoding="utf-8")
    (tmp / "twice.yaml").write_text(ROS.format(image="small.pgm", res=0.5) + "resolution: 0.25\n", encoding="utf-8")
    torch.save({"format": "cleaning-robot-checkpoint/1", "algo": "ppo", "trainer": 5}, tmp / "trainer5.pt")


def _ui(*args: str) -> Command:
    return lambda tmp: cli(tmp, [a.replace("TMP", str(tmp)) for a in args], timeout=120, module="pipeline.ui")


def _ui_port_in_use(tmp: Path) -> tuple[int, str]:
    evaluate()(tmp)  # a store with runs, so only the port is wrong
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        return cli(tmp, [f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"port={taken.getsockname()[1]}"], timeout=120,
                   module="pipeline.ui")


def _nothing_made(tmp: Path) -> list[str]:
    made = [p.name for p in (tmp / "nope", tmp / "mlfow.db") if p.exists()]
    return [f"made {made}"] if made else []


def _ship(name: str) -> Command:
    from components.policies import shipped_policy_path

    return lambda tmp: cli(tmp, [str(shipped_policy_path("cleaner")), name], timeout=120, module="pipeline.ship_policy")


def _policy_files() -> set[Path]:
    from components.policies import shipped_policy_path

    folder = shipped_policy_path("cleaner").parent
    return {*folder.glob("*.pt"), *folder.parent.glob("*.pt")}


#: The policies the project ships (cleaner, cleaner_online, ...), as found before any case runs.
SHIPPED = _policy_files()


def _no_stray_policy(tmp: Path) -> list[str]:
    stray = sorted(p.name for p in _policy_files() - SHIPPED)
    return [f"wrote {stray}"] if stray else []


def _results(tmp: Path, folder: str = "e") -> dict:
    return json.loads((tmp / folder / "results.json").read_text())


def _log(tmp: Path, folder: str) -> str:
    return "".join(p.read_text() for p in (tmp / folder).glob("*.log"))


def _rows_file(tmp: Path, name: str, rows: list[str]) -> Path:
    path = tmp / name
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def _pockets(tmp: Path) -> tuple[int, str]:
    _rows_file(tmp, "pockets.txt", [".#" * 500 if r % 2 == 0 else "#" * 1000 for r in range(1000)])
    return evaluate("env.map=TMP/pockets.txt")(tmp)


def _open_room(tmp: Path) -> tuple[int, str]:
    _rows_file(tmp, "open3000.txt", ["." * 3000] * 3000)
    return evaluate("env.map=TMP/open3000.txt", "eval.max_steps=50000")(tmp)


def _sixteen_bit(tmp: Path) -> tuple[int, str]:
    from PIL import Image

    wide = PIXELS.astype(np.uint16) * 257
    Image.fromarray(wide).save(tmp / "wide.png")
    h, w = wide.shape
    (tmp / "wide.pgm").write_bytes(f"P5\n{w} {h}\n65535\n".encode() + wide.astype(">u2").tobytes())
    out = []
    for image in ("wide.png", "wide.pgm"):
        (tmp / f"{image}.yaml").write_text(ROS.format(image=image, res=0.5), encoding="utf-8")
        out.append(evaluate(f"env.map=TMP/{image}.yaml", f"hydra.run.dir=TMP/{image}-run")(tmp))
    return max(c for c, _ in out), "".join(e for _, e in out)


def _same_floor(tmp: Path) -> list[str]:
    png, pgm = (_results(tmp, f"{image}-run")["free_tiles"] for image in ("wide.png", "wide.pgm"))
    return [] if png == pgm else [f"16-bit PNG: {png} free tiles, the same PGM: {pgm}"]


def _first_coverage(tmp: Path) -> list[str]:
    shown = [float(c) for c in re.findall(r"rows playing, coverage ([0-9.]+)%", _log(tmp, "e"))]
    if not shown:
        return ["no progress line"]
    return [] if shown[0] < 100.0 and shown == sorted(shown) else [f"progress coverage {shown}"]


def _progress(tmp: Path) -> tuple[int, str]:
    _rows_file(tmp, "open500.txt", ["." * 500] * 500)
    return evaluate("env.map=TMP/open500.txt")(tmp)


def _pocket_plan(tmp: Path) -> tuple[int, str]:
    proc = start(tmp, ["task=plan", f"env.map={tmp / 'pocket.txt'}", "env.start=[0,0]", "plan.planner=zigzag",
                       f"hydra.run.dir={tmp / 'e'}"], stdout=subprocess.PIPE)
    out, err = proc.communicate(timeout=300)
    (tmp / "plan.txt").write_text(out)
    return proc.returncode, err


def _pocket_said(tmp: Path) -> list[str]:
    log, out = _log(tmp, "e"), (tmp / "plan.txt").read_text()
    problems = [] if "14 of 15 free tiles cannot be reached from the start (0, 0)" in log else [
        "the unreachable-part warning does not name the start (0, 0)"]
    said = "coverage 100.0% of the 1 tile the start (0, 0) reaches (6.7% of the 15 free tiles)" in out
    return problems + ([] if said else ["the plan's coverage does not say the share of the floor"])


def _sigterm(tmp: Path) -> tuple[int, str]:
    proc = start(tmp, tiny(tmp, **{"train.frames": "100000000", "train.max_seconds": "null"}))
    wait_for_checkpoint(tmp, proc)
    time.sleep(1.0)
    proc.terminate()
    return proc.wait(timeout=120), proc.stderr.read()


STUDY = ["study=shaping", "study.n_trials=1", "study.seeds=[0]", "study.zero_shot_map=null", "env.n_envs=8",
         "env.max_steps=200", "train.frames=16384", "algo.config.frames_per_batch=1024", "train.eval_every=4",
         "train.progress=false", "tracking.system_metrics=false"]


def _study_args(tmp: Path) -> list[str]:
    return [*STUDY, f"train.checkpoint_dir={tmp / 'ckpt'}", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"study.storage=sqlite:///{tmp}/optuna.db", f"hydra.run.dir={tmp / 'run'}"]


def _study_sigterm_then_rerun(tmp: Path) -> tuple[int, str]:
    proc = start(tmp, _study_args(tmp))
    wait_for_checkpoint(tmp, proc)
    proc.terminate()
    code, err = proc.wait(timeout=120), proc.stderr.read()
    parent = [r.info.status for r in _study_runs(tmp) if r.data.tags.get("study_role") == "parent"]
    again = start(tmp, _study_args(tmp), stdout=subprocess.PIPE)
    out, err2 = again.communicate(timeout=900)
    (tmp / "rerun.txt").write_text(json.dumps({"code": again.returncode, "out": out, "parent_after_kill": parent}))
    return code, err + ("" if again.returncode == 0 else err2) + ("Traceback\n" if "Traceback" in err2 else "")


def _study_runs(tmp: Path) -> list:
    exp = client(tmp).get_experiment_by_name("cleaning-robot-shaping")
    return client(tmp).search_runs([exp.experiment_id]) if exp else []


def _study_true(tmp: Path) -> list[str]:
    import optuna

    rerun = json.loads((tmp / "rerun.txt").read_text())
    trials = sorted(t.state.name for t in optuna.load_study(study_name="shaping",
                                                            storage=f"sqlite:///{tmp}/optuna.db").trials)
    # The counts line (the rankings' lines, which come first, start alike since the answer is said once).
    summary = next((ln for ln in rerun["out"].splitlines() if ln.startswith("study shaping:") and " running," in ln), "")
    runs = _study_runs(tmp)
    parent = [r.info.status for r in runs if r.data.tags.get("study_role") == "parent"]
    problems = [] if trials == ["COMPLETE", "FAIL"] else [f"trials {trials}"]
    problems += [] if rerun["parent_after_kill"] == ["KILLED"] else [f"parent after SIGTERM {rerun['parent_after_kill']}"]
    problems += [] if parent == ["FINISHED"] and rerun["code"] == 0 else [f"rerun exit {rerun['code']}, parent {parent}"]
    return problems + ([] if "0 running" in summary and "1 failed" in summary else [f"summary {summary!r}"])


def _server_killed(tmp: Path) -> tuple[int, str]:
    """Train against a real server, kill it whole, then bring it back and resume."""
    port = free_port()
    url, store = f"http://127.0.0.1:{port}", tmp / "server"
    args = tiny(tmp, **{"tracking.uri": url, "train.frames": "100000000", "train.max_seconds": "null"})
    server = start_server(store, port)
    try:
        proc = start(tmp, args)
        wait_for_checkpoint(tmp, proc, 2 * BATCH)
        kill_server(server)
        killed = time.monotonic()
        code, err = proc.wait(timeout=600), proc.stderr.read()
        took = time.monotonic() - killed
        server = start_server(store, port)
        resumed = cli(tmp, args + ["train.resume=true", "train.max_seconds=3"])
        run = next(iter(train_runs_at(url)), None)
        facts = {"took_s": took, "resumed": resumed[0], "state": run.info.status if run else None,
                 "history": history_problems(tmp, run.info.run_id, run_frames(url, run), uri=url) if run else []}
    finally:
        kill_server(server)
    (tmp / "server.json").write_text(json.dumps(facts))
    return code, err + ("" if resumed[0] == 0 else resumed[1])


def train_runs_at(uri: str) -> list:
    from mlflow.tracking import MlflowClient

    c = MlflowClient(tracking_uri=uri)
    exp = c.get_experiment_by_name("cleaning-robot")
    return c.search_runs([exp.experiment_id]) if exp else []


def run_frames(uri: str, run) -> int:
    from mlflow.tracking import MlflowClient

    return int(max(m.step for m in MlflowClient(tracking_uri=uri).get_metric_history(run.info.run_id,
                                                                                   "perf/frames_per_s")))


def _server_truth(tmp: Path) -> list[str]:
    facts = json.loads((tmp / "server.json").read_text())
    problems = [] if facts["took_s"] < 60 else [f"the trainer took {facts['took_s']:.0f} s to stop"]
    problems += [] if facts["resumed"] == 0 and facts["state"] == "FINISHED" else [f"resume: {facts}"]
    return problems + facts["history"]


def _study_in_mlflow(tmp: Path) -> tuple[int, str]:
    evaluate()(tmp)
    return cli(tmp, ["study=shaping", "study.n_trials=1", f"study.storage=sqlite:///{tmp}/mlflow.db",
                     f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"hydra.run.dir={tmp / 'run'}"])


def _no_optuna_tables(tmp: Path) -> list[str]:
    from components.tracking.store_guard import sqlite_tables

    found = {"studies", "trials"} & sqlite_tables(tmp / "mlflow.db")
    return [f"Optuna tables {sorted(found)} in mlflow.db"] if found else []


def _budget_frames(tmp: Path) -> list[str]:
    frames = json.loads((tmp / "run" / "results.json").read_text())["train"]["frames"]
    said = "is not a whole number of batches of 1024 frames" in _log(tmp, "run")
    return [] if frames == 2048 and said else [f"{frames} frames, said: {said}"]


CASES_29 = [
    Case("lane_tour among the planners of task=evaluate", evaluate(
        "eval.planners=[lane_tour,cleaner,boustrophedon,zigzag]", "planners.lane_tour.kicks=5"), 0, "", None,
         lambda tmp: [] if len(_results(tmp)["planners"]) == 4 else ["results.json lacks planners"]),
    Case("superscript digit in a text map's heading", evaluate("env.map=TMP/heading.txt"), 2,
         "expected a heading 0..7 after 'heading=', got '\u00b2'", None),
    Case("superscript digit in a MovingAI height", evaluate("env.map=TMP/height.map"), 2,
         "expected height as an integer >= 1, got '\u00b2'", None),
    Case("seed=2**70 (train)", plain({"seed": SEED_2_70}), 2, "seed: expected an integer >= 0 and below 2**32", None),
    Case("seed=2**70 (evaluate)", evaluate(f"seed={SEED_2_70}"), 2, "seed: expected an integer >= 0 and below 2**32",
         None),
    Case("ROS map of 2x2 pixels at resolution 10000", evaluate("env.map=TMP/huge.yaml"), 2,
         "makes the 2x2-pixel image 40000x40000 tiles", None, max_seconds=60),
    Case("train.init_from with trainer=5", plain({"train.init_from": "TMP/trainer5.pt"}), 2,
         "train.init_from: expected a training checkpoint holding the trainer's weights, got trainer=int", None),
    Case("pipeline.ui on a junk SQLite file", _ui("tracking.uri=sqlite:///TMP/corrupt.db", "serve=false"), 2,
         "is not a SQLite database", None),
    Case("1000x1000 map of one-tile pockets", _pockets, 0, "", None, max_seconds=90),
    Case("3000x3000 open room, zigzag for 50,000 steps", _open_room, 0, "", None, max_seconds=240),
    Case("tracking server killed during training", _server_killed, 1, "stopped answering (connection refused",
         None, _server_truth),
    Case("16-bit PNG in a ROS map", _sixteen_bit, 0, "", None, _same_floor),
    Case("env.block_corner_cutting=no", plain({"env.block_corner_cutting": "no"}), 2,
         "env.block_corner_cutting: expected true or false, got 'no'", None),
    Case("train.resume=no", plain({"train.resume": "no"}), 2, "train.resume: expected true or false, got 'no'", None),
    Case("planners.tour.disk_cache=off", evaluate("planners.tour.disk_cache=off"), 2,
         "planners.tour.disk_cache: expected true or false, got 'off'", None),
    Case("tracking.uri=sqlite:///:memory: (train)", plain({"tracking.uri": "sqlite:///:memory:"}), 2,
         "an in-memory SQLite store loses every run", None),
    Case("tracking.uri=sqlite:///:memory: (evaluate)", evaluate("tracking.uri=sqlite:///:memory:"), 2,
         "an in-memory SQLite store loses every run", None),
    Case("form feed inside a text-map row", evaluate("env.map=TMP/formfeed.txt"), 2,
         "unknown tile character '\\x0c'", None),
    Case("U+2028 inside a text-map row", evaluate("env.map=TMP/separator.txt"), 2, "LINE SEPARATOR", None),
    Case("train.frames=4096 under a batch of 8192", plain({"train.frames": "4096", "algo.config.frames_per_batch":
                                                           "8192"}), 2, "expected at least one batch", None),
    Case("train.frames=1500 in batches of 1024", plain({"train.frames": "1500"}), 0, "", "FINISHED", _budget_frames),
    Case("SIGTERM during training", _sigterm, 143, "interrupted: stopped by SIGTERM", "KILLED"),
    Case("SIGTERM during study=shaping, then a rerun", _study_sigterm_then_rerun, 143,
         "interrupted: stopped by SIGTERM", None, _study_true),
    Case("progress line of a long evaluation", _progress, 0, "", None, _first_coverage),
    Case("task=plan from a one-tile pocket", _pocket_plan, 0, "", None, _pocket_said),
    Case("study.storage in the MLflow store", _study_in_mlflow, 2, "study.storage: expected a database of its own",
         None, _no_optuna_tables),
    Case("pipeline.ui on a mistyped store path", _ui("tracking.uri=sqlite:///TMP/nope/mlfow.db", "serve=false"), 2,
         "no such file", None, _nothing_made),
    Case("quoted resolution in a ROS map", evaluate("env.map=TMP/quoted.yaml"), 2,
         "a quoted string (write resolution: 0.05 without the quotes", None),
    Case("duplicate key in a ROS map", evaluate("env.map=TMP/twice.yaml"), 2, "duplicate key 'resolution'", None),
    Case("a folder as tracking.uri: not listed as allowed", evaluate("tracking.uri=TMP/folder"), 2,
         "expected an MLflow store such as 'sqlite:///mlflow.db' (a SQLite file) or an http(s):// server", None),
    Case("pipeline.ui on a port in use", _ui_port_in_use, 2, "is in use (another server?)", None),
    Case("pipeline.ui port=99999", _ui("port=99999"), 2, "port expected a number from 1 to 65535", None),
    Case("ship_policy with an empty name", _ship(""), 2, "NAME: expected a plain name", None, _no_stray_policy),
    Case("ship_policy with the name '..'", _ship(".."), 2, "NAME: expected a plain name", None, _no_stray_policy),
]

__all__ = ["CASES_29", "files_29"]
