"""Fault matrix: every fault case of issue 21 through the real command line and MLflow store.

Each case runs ``python -m pipeline.run`` in a fresh folder (its own SQLite store) and
reports one JSON line: the exit status against the expected one, whether stderr holds
exactly one ``error:`` / ``interrupted:`` / ``warning:`` line with the expected words and
no traceback, the MLflow run state against the truth (no run, FINISHED, FAILED, KILLED),
and, for the kill-and-resume cases, the metric-history checks (no step twice or missing,
the running episode count never down, one Fig. 9 point per iteration that finished
episodes). The last line sums up: the target is every case correct, zero tracebacks.

Mounting a tmpfs (full disk, read-only folders) needs root; those cases are reported as
skipped elsewhere. Usage: ``python benchmarks/reliability/fault_matrix.py [--only NAME ...]``
(about 6 minutes on a quiet 2-core machine).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mlflow.tracking import MlflowClient  # noqa: E402

RUN = "ppo-all-empty5x5-s0"
FRAMES, BATCH = 4096, 1024


def tiny(tmp: Path, **extra: str) -> list[str]:
    args = {"env.map": "empty5x5", "env.start": "fixed", "train.episodes": "null", "train.eval_policies": "[policy]",
            "env.n_envs": "8", "env.max_steps": "60", "train.frames": str(FRAMES),
            "algo.config.frames_per_batch": str(BATCH), "train.eval_maps": "[empty5x5]",
            "train.eval_planners": "[zigzag]", "train.eval_every": "2", "train.eval_episodes": "1",
            "train.progress": "false", "train.target_steps": "null", "train.checkpoint_every": "1",
            "tracking.uri": f"sqlite:///{tmp}/mlflow.db", "train.checkpoint_dir": str(tmp / "ckpt"),
            "hydra.run.dir": str(tmp / "run"), "eval.pictures": "false", "tracking.system_metrics": "false"}
    args.update(extra)
    return [f"{k}={v}" for k, v in args.items()]


def start(tmp: Path, args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline.run", *args], cwd=tmp, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def cli(tmp: Path, args: list[str], timeout: float = 600) -> tuple[int, str]:
    proc = start(tmp, args)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def client(tmp: Path) -> MlflowClient:
    return MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")


def train_runs(tmp: Path) -> list:
    if not (tmp / "mlflow.db").is_file():
        return []
    exp = client(tmp).get_experiment_by_name("cleaning-robot")
    return client(tmp).search_runs([exp.experiment_id]) if exp else []


def wait_for_checkpoint(tmp: Path, proc: subprocess.Popen, frames: int = 0, deadline_s: float = 300) -> None:
    import torch

    end = time.time() + deadline_s
    while proc.poll() is None and time.time() < end:
        for path in (tmp / "ckpt").glob("*/*/last.pt"):
            try:
                if torch.load(path, weights_only=True)["loop"]["frames"] >= frames:
                    return
            except Exception:  # noqa: BLE001 - mid-write; look again
                pass
        time.sleep(0.1)


def history_problems(tmp: Path, run_id: str, frames: int = FRAMES) -> list[str]:
    """What breaks "one uninterrupted run's history" in ``run_id``'s metrics (empty: nothing)."""
    c, problems = client(tmp), []
    run = c.get_run(run_id)
    hist = {k: [(m.step, m.value) for m in c.get_metric_history(run_id, k)] for k in run.data.metrics}
    every = list(range(BATCH, frames + 1, BATCH))
    for key, points in hist.items():
        steps = [s for s, _ in points]
        if len(steps) != len(set(steps)):
            problems.append(f"{key}: a step logged twice")
        if (key == "perf/frames_per_s" or key == "train/episodes") and sorted(steps) != every:
            problems.append(f"{key}: steps {sorted(steps)}, expected {every}")
    counts = [v for _, v in sorted(hist.get("train/episodes", []))]
    if counts != sorted(counts):
        problems.append("train/episodes went down")
    count_at = dict(hist.get("train/episodes", []))
    expected = {int(count_at.get(s, -1)): v for s, v in hist.get("train/episode_steps", [])}
    if dict(hist.get("episodes/episode_steps", [])) != expected:
        problems.append("Fig. 9 points differ from the iterations that finished episodes")
    return problems


@dataclass
class Case:
    """One fault: how to provoke it, and what is true afterwards."""

    name: str
    run: Callable[[Path], tuple[int, str]]
    exit: int
    line: str  # words of the one line on stderr ("" : no such line expected)
    state: str | None  # the training run's true state (None: no run may exist)
    check: Callable[[Path], list[str]] = field(default=lambda tmp: [])
    needs_mount: bool = False


def mount(folder: Path, size: str, read_only: bool = False) -> Path:
    folder.mkdir(exist_ok=True)
    opts = f"size={size}" + (",ro" if read_only else "")
    subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(folder)], check=True, capture_output=True)
    return folder


def _kill_then_two_resumes(tmp: Path) -> tuple[int, str]:
    proc = start(tmp, tiny(tmp))
    wait_for_checkpoint(tmp, proc, BATCH)
    proc.kill()
    proc.wait()
    rivals = [start(tmp, tiny(tmp, **{"train.resume": "true"})) for _ in range(2)]
    outs = [(p.wait(timeout=600), p.stderr.read()) for p in rivals]
    codes = sorted(code for code, _ in outs)
    loser = next((err for code, err in outs if code == 2), "")
    return (0 if codes == [0, 2] else max(codes)), loser + "".join(e for c, e in outs if c != 2 and "Traceback" in e)


def _kill_at_random_then_resume(tmp: Path) -> tuple[int, str]:
    for frames, extra in ((BATCH, 0.3), (2 * BATCH, 1.7), (3 * BATCH, 0.0)):
        proc = start(tmp, tiny(tmp, **({"train.resume": "true"} if (tmp / "ckpt").exists() else {})))
        wait_for_checkpoint(tmp, proc, frames)
        time.sleep(extra)
        proc.kill()
        proc.wait()
    return cli(tmp, tiny(tmp, **{"train.resume": "true"}))


def _sigint(tmp: Path) -> tuple[int, str]:
    proc = start(tmp, tiny(tmp, **{"train.frames": "100000000", "train.max_seconds": "null"}))
    wait_for_checkpoint(tmp, proc)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    return proc.wait(timeout=120), proc.stderr.read()


def _resume_changed(tmp: Path) -> tuple[int, str]:
    for name, room in (("A", ".....\n" * 5), ("B", ".....\n.#...\n.....\n...#.\n.....\n")):
        (tmp / name).mkdir()
        (tmp / name / "room.txt").write_text(room)
    cli(tmp, tiny(tmp, **{"env.map": str(tmp / "A" / "room.txt")}))
    return cli(tmp, tiny(tmp, **{"env.map": str(tmp / "B" / "room.txt"), "shaping.base": "3.0",
                                 "train.resume": "true"}))


def _finished_resumed(tmp: Path) -> tuple[int, str]:
    cli(tmp, tiny(tmp, **{"tracking.register_untrained": "true"}))
    return cli(tmp, tiny(tmp, **{"tracking.register_untrained": "true", "train.resume": "true"}))


def _versions(tmp: Path, expected: int) -> list[str]:
    runs = train_runs(tmp)
    n = len(client(tmp).search_model_versions(f"run_id='{runs[0].info.run_id}'")) if runs else 0
    return [] if n == expected else [f"{n} model versions, expected {expected}"]


def _two_first_runs(tmp: Path) -> tuple[int, str]:
    procs = [start(tmp, tiny(tmp, **{"hydra.run.dir": str(tmp / f"run{i}")})) for i in range(2)]
    outs = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    return max(c for c, _ in outs), "".join(e for _, e in outs)


def _distinct_names(tmp: Path) -> list[str]:
    names = sorted(r.info.run_name for r in train_runs(tmp))
    rooms = [r for r in client(tmp).search_runs([client(tmp).get_experiment_by_name(
        "cleaning-robot-evaluate").experiment_id]) if "mlflow.parentRunId" not in r.data.tags]
    problems = [] if names == [RUN, f"{RUN}-r2"] else [f"run names {names}"]
    return problems + ([] if len(rooms) == 1 else [f"{len(rooms)} baseline room runs, expected 1"])


def _silent_server(tmp: Path) -> tuple[int, str]:
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        t0 = time.monotonic()
        code, err = cli(tmp, tiny(tmp, **{"tracking.uri": f"http://127.0.0.1:{silent.getsockname()[1]}"}))
    return code, err + ("" if time.monotonic() - t0 < 30 else "\nslower than 30 s")


def _read_only_store(tmp: Path) -> tuple[int, str]:
    cli(tmp, ["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[zigzag]",
              "eval.pictures=false", f"hydra.run.dir={tmp / 'e'}", f"tracking.uri=sqlite:///{tmp}/src.db"])
    store = mount(tmp / "ro", "16m")
    shutil.copy(tmp / "src.db", store / "mlflow.db")
    subprocess.run(["mount", "-o", "remount,ro", str(store)], check=True)
    return cli(tmp, tiny(tmp, **{"tracking.uri": f"sqlite:///{store}/mlflow.db"}))


def _files(tmp: Path) -> None:
    (tmp / "corrupt.db").write_bytes(bytes(range(256)) * 4)
    (tmp / "folder").mkdir()
    (tmp / "huge.map").write_text("type octile\nheight 1000000\nwidth 1000000\nmap\n...\n...\n")
    (tmp / "floor.pgm").write_bytes(b"P5\n40 20\n255\n" + bytes([254]) * 1600)
    (tmp / "floor.yaml").write_text("image: floor.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\n")
    (tmp / "tiny.yaml").write_text("image: floor.pgm\nresolution: 1e-9\norigin: [0.0, 0.0, 0.0]\n")


def plain(extra: dict[str, str], *more: str) -> Callable[[Path], tuple[int, str]]:
    return lambda tmp: cli(tmp, [a.replace("TMP", str(tmp)) for a in tiny(tmp, **extra)] + list(more))


def evaluate(*more: str) -> Callable[[Path], tuple[int, str]]:
    return lambda tmp: cli(tmp, ["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[zigzag]",
                                 "eval.pictures=false",
                                 f"hydra.run.dir={tmp / 'e'}", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
                                 *[a.replace("TMP", str(tmp)) for a in more]])


CASES = [
    Case("two resumes of one killed run at once", _kill_then_two_resumes, 0, "is not free: process", "FINISHED",
         lambda tmp: history_problems(tmp, train_runs(tmp)[0].info.run_id)),
    Case("kills at random moments, then resume", _kill_at_random_then_resume, 0, "", "FINISHED",
         lambda tmp: history_problems(tmp, train_runs(tmp)[0].info.run_id)),
    Case("resume with another room and R", _resume_changed, 2, "trained with other settings", "FINISHED"),
    Case("resume of a finished run", _finished_resumed, 0, "", "FINISHED", lambda tmp: _versions(tmp, 1)),
    Case("read-only checkpoint_dir", lambda tmp: cli(tmp, tiny(tmp, **{"train.checkpoint_dir": str(
        mount(tmp / "ro", "1m", read_only=True) / "ckpt")})), 2, "train.checkpoint_dir: expected a folder that can",
         None, needs_mount=True),
    Case("study.n_trials=0", lambda tmp: cli(tmp, ["study=shaping", "study.n_trials=0",
                                                   f"study.storage=sqlite:///{tmp}/optuna.db",
                                                   f"tracking.uri=sqlite:///{tmp}/mlflow.db",
                                                   f"hydra.run.dir={tmp / 'run'}"]),
         2, "study.n_trials: expected a positive integer", None,
         lambda tmp: [] if not (tmp / "optuna.db").exists() or not __import__("optuna").get_all_study_summaries(
             f"sqlite:///{tmp}/optuna.db") else ["an empty Optuna study exists"]),
    Case("full disk (64 KiB tmpfs)", lambda tmp: cli(tmp, tiny(tmp, **{"train.checkpoint_dir": str(
        mount(tmp / "full", "64k") / "ckpt")})), 1, "No space left on device", "FAILED", needs_mount=True),
    Case("train.checkpoint_every=0", plain({"train.checkpoint_every": "0"}), 2, "train.checkpoint_every", None),
    Case("SIGINT", _sigint, 130, "interrupted: stopped by SIGINT", "KILLED"),
    Case("0 finished episodes", plain({"env.map": "living20", "env.max_steps": "500", "train.eval_every": "0",
                                       "train.frames": "2048"}), 0, "learned nothing: 0 training episodes",
         "FINISHED", lambda tmp: _versions(tmp, 0)),
    Case("train.max_seconds=0", plain({"train.max_seconds": "0"}), 0, "the weights are unchanged", "FINISHED",
         lambda tmp: _versions(tmp, 0)),
    Case("PGM raster 40x40 under a 40x20 header", evaluate("env.map=TMP/floor.yaml"), 2, "header says 40x20", None),
    Case("train.eval_maps=[nope]", plain({"train.eval_maps": "[nope]"}), 2, "train.eval_maps: unknown map", None),
    Case("train.eval_planners=[nope]", plain({"train.eval_planners": "[nope]"}), 2, "train.eval_planners:", None),
    Case("train.eval_episodes=0", plain({"train.eval_episodes": "0"}), 2, "train.eval_episodes:", None),
    Case("read-only store", _read_only_store, 2, "Read-only file system", None, needs_mount=True),
    Case("corrupt SQLite (train)", plain({"tracking.uri": "sqlite:///TMP/corrupt.db"}), 2, "not a SQLite", None),
    Case("corrupt SQLite (evaluate)", evaluate("tracking.uri=sqlite:///TMP/corrupt.db"), 2, "not a SQLite", None),
    Case("evaluate into a folder", evaluate("tracking.uri=TMP/folder"), 2, "tracking.uri: expected", None),
    Case("evaluate into bogus://", evaluate("tracking.uri=bogus://x"), 2, "tracking.uri: expected", None),
    Case("server that never answers", _silent_server, 2, "no answer from the server within 10 s", None),
    Case("two first runs on a new store", _two_first_runs, 0, "", "FINISHED", _distinct_names),
    Case("env.n_envs=200000000", plain({"env.n_envs": "200000000"}), 2, "env.n_envs: 200000000 rows", None),
    Case("MovingAI header 10^6 x 10^6", evaluate("env.map=TMP/huge.map"), 2, "expected 1000000 map rows", None),
    Case("non-ASCII path", plain({}, "env.map=/tmp/\u00e9/room.txt"), 2, "quote a value", None),
    Case("resolution: 1e-9", evaluate("env.map=TMP/tiny.yaml"), 2, "which YAML reads as text", None),
    Case("unknown key", plain({}, "train.frame=5"), 2, "nearest valid keys are ['train.frames'", None),
]


def judge(case: Case, tmp: Path, code: int, err: str) -> dict:
    lines = [ln for ln in err.splitlines() if ln.startswith(("error:", "interrupted:", "warning: run"))]
    one_line = (len(lines) == 1 and case.line in lines[0]) if case.line else not [
        ln for ln in lines if ln.startswith("error:")]
    runs = train_runs(tmp)
    states = sorted({r.info.status for r in runs})
    state_ok = not runs if case.state is None else (states == [case.state])
    problems = case.check(tmp)
    ok = code == case.exit and one_line and state_ok and not problems and "Traceback" not in err
    return {"case": case.name, "ok": ok, "exit": code, "expected_exit": case.exit, "one_line": one_line,
            "line": lines[0][:200] if lines else None, "traceback": "Traceback" in err, "mlflow_states": states,
            "true_state": case.state or "no run", "history_problems": problems}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="run the cases whose names contain these words")
    args = parser.parse_args()
    root = os.geteuid() == 0
    results = []
    for case in CASES:
        if args.only and not any(w in case.name for w in args.only):
            continue
        if case.needs_mount and not root:
            print(json.dumps({"case": case.name, "skipped": "needs root to mount a tmpfs"}), flush=True)
            continue
        tmp = Path(tempfile.mkdtemp(prefix="fault-"))
        try:
            _files(tmp)
            t0 = time.perf_counter()
            try:
                code, err = case.run(tmp)
                result = {**judge(case, tmp, code, err), "seconds": round(time.perf_counter() - t0, 1)}
            except Exception as exc:  # noqa: BLE001 - the matrix goes on; the case counts as wrong
                result = {"case": case.name, "ok": False, "traceback": False,
                          "harness_error": f"{type(exc).__name__}: {exc}"[:300]}
        finally:
            for folder in ("ro", "full"):
                subprocess.run(["umount", str(tmp / folder)], capture_output=True)
            shutil.rmtree(tmp, ignore_errors=True)
        results.append(result)
        print(json.dumps(result), flush=True)
    print(json.dumps({"cases": len(results), "correct": sum(r["ok"] for r in results),
                      "tracebacks": sum(r["traceback"] for r in results)}), flush=True)


if __name__ == "__main__":
    main()
