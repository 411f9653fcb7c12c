"""Fault matrix: every fault case of issues 21 and 29 through the real command line and MLflow store.

Each case runs ``python -m pipeline.run`` (or ``pipeline.ui``, ``pipeline.ship_policy``) in a
fresh folder (its own SQLite store) and reports one JSON line: the exit status against the
expected one, whether stderr holds exactly one ``error:`` / ``interrupted:`` / ``warning:``
line with the expected words and no traceback, the MLflow run state against the truth (no
run, FINISHED, FAILED, KILLED), the case's own checks (for the kill-and-resume cases the
metric history: no step twice or missing, the running episode count never down, one Fig. 9
point per iteration that finished episodes) and, for the faults that were hangs, its time
limit. The last line sums up: the target is every case correct, zero tracebacks. The shared
parts are in :mod:`benchmarks.reliability.fault_harness`, issue 29's cases in
:mod:`benchmarks.reliability.fault_cases_29`.

Mounting a tmpfs (full disk, read-only folders) needs root; those cases are reported as
skipped elsewhere. Usage: ``python benchmarks/reliability/fault_matrix.py [--only WORD ...]``
(about 20 minutes on a quiet 2-core machine: two cases start an ``mlflow server``, two load
or play a 3000x3000 room).
"""

from __future__ import annotations

import argparse
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks.reliability.fault_cases_29 import CASES_29, files_29  # noqa: E402
from benchmarks.reliability.fault_harness import (BATCH, RUN, Case, cli, client, evaluate, history_problems,  # noqa: E402
                                                  mount, plain, run_cases, start, tiny, train_runs,
                                                  wait_for_checkpoint)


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


CASES_21 = [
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


def _all_files(tmp: Path) -> None:
    _files(tmp)
    files_29(tmp)


CASES = CASES_21 + CASES_29


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", help="run the cases whose names contain these words")
    run_cases(CASES, parser.parse_args().only, _all_files)


if __name__ == "__main__":
    main()
