"""What every case of the fault matrix shares: the commands it runs, the store it reads, the judge.

A case runs the real command line (``python -m pipeline.run``, ``pipeline.ui``,
``pipeline.ship_policy``) in a fresh folder with its own SQLite store, and is judged on the
exit status, the one ``error:`` / ``interrupted:`` / ``warning: run`` line on stderr (with
the expected words, no traceback), the training run's MLflow state against the truth, its
own checks (the metric history, files), and, where it has one, a time limit.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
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


def start(tmp: Path, args: Sequence[str], module: str = "pipeline.run", stdout: int | None = None) -> subprocess.Popen:
    """``python -m module ARGS`` in ``tmp`` (SIGINT at its default, as in a terminal's foreground)."""
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=tmp,
                            stdout=subprocess.DEVNULL if stdout is None else stdout, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def cli(tmp: Path, args: Sequence[str], timeout: float = 600, module: str = "pipeline.run") -> tuple[int, str]:
    proc = start(tmp, args, module)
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


def history_problems(tmp: Path, run_id: str, frames: int = FRAMES, uri: str | None = None) -> list[str]:
    """What breaks "one uninterrupted run's history" in ``run_id``'s metrics (empty: nothing)."""
    c, problems = (client(tmp) if uri is None else MlflowClient(tracking_uri=uri)), []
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
    max_seconds: float | None = None  # the whole case's time limit, where the fault was a hang


def mount(folder: Path, size: str, read_only: bool = False) -> Path:
    folder.mkdir(exist_ok=True)
    opts = f"size={size}" + (",ro" if read_only else "")
    subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(folder)], check=True, capture_output=True)
    return folder


def plain(extra: dict[str, str], *more: str) -> Callable[[Path], tuple[int, str]]:
    """A tiny training with ``extra`` settings (``TMP`` stands for the case's folder)."""
    return lambda tmp: cli(tmp, [a.replace("TMP", str(tmp)) for a in tiny(tmp, **extra)] + list(more))


def evaluate(*more: str) -> Callable[[Path], tuple[int, str]]:
    """``task=evaluate`` of zigzag on ``empty5x5``, then ``more`` (``TMP`` stands for the case's folder)."""
    return lambda tmp: cli(tmp, ["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[zigzag]",
                                 "eval.pictures=false",
                                 f"hydra.run.dir={tmp / 'e'}", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
                                 *[a.replace("TMP", str(tmp)) for a in more]])


def judge(case: Case, tmp: Path, code: int, err: str, seconds: float) -> dict:
    lines = [ln for ln in err.splitlines() if ln.startswith(("error:", "interrupted:", "warning: run"))]
    one_line = (len(lines) == 1 and case.line in lines[0]) if case.line else not [
        ln for ln in lines if ln.startswith("error:")]
    runs = train_runs(tmp)
    states = sorted({r.info.status for r in runs})
    state_ok = not runs if case.state is None else (states == [case.state])
    problems = case.check(tmp)
    if case.max_seconds is not None and seconds > case.max_seconds:
        problems.append(f"took {seconds:.0f} s, more than {case.max_seconds:.0f} s")
    ok = code == case.exit and one_line and state_ok and not problems and "Traceback" not in err
    return {"case": case.name, "ok": ok, "exit": code, "expected_exit": case.exit, "one_line": one_line,
            "line": lines[0][:200] if lines else None, "traceback": "Traceback" in err, "mlflow_states": states,
            "true_state": case.state or "no run", "problems": problems, "seconds": round(seconds, 1)}


def run_cases(cases: Sequence[Case], only: Sequence[str] | None, files: Callable[[Path], None]) -> None:
    """Run each case (those whose names hold a word of ``only``) in a fresh folder, one JSON line each,
    then the summary line."""
    root = os.geteuid() == 0
    results = []
    for case in cases:
        if only and not any(w in case.name for w in only):
            continue
        if case.needs_mount and not root:
            print(json.dumps({"case": case.name, "skipped": "needs root to mount a tmpfs"}), flush=True)
            continue
        tmp = Path(tempfile.mkdtemp(prefix="fault-"))
        try:
            files(tmp)
            t0 = time.perf_counter()
            try:
                code, err = case.run(tmp)
                result = judge(case, tmp, code, err, time.perf_counter() - t0)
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
