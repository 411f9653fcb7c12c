"""Peak memory of an evaluation: it must be bounded by the room, not by the episode.

Each case runs the real command line (``python -m pipeline.run task=evaluate ...``) in a
child process and reports the child's peak resident set size (``wait4``'s ``ru_maxrss``),
as one JSON line:

- ``zigzag+greedy 300x300``: ``eval.planners=[zigzag,greedy]`` on a 300x300 room (90k-step
  episodes). Target: at most 1 GiB.
- ``zigzag+greedy 64x64 x4096``: the same planners, 4096 episodes from random starts, run as
  4096 env rows of a 64x64 room.
- ``imports``: the same command stopped by a bad key right after start-up: the floor every
  case shares (the evaluate task's imports: torch, torchrl, numba).

Usage: ``python benchmarks/reliability/eval_memory.py [--cases NAME ...] [--quick]`` (``--quick``: 100x100
and 32x32 x512, for a smoke run).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TARGET_300_MIB = 1024


def room_text(height: int, width: int) -> str:
    """An open room with a few rectangular pieces of furniture and a wall with a door."""
    rows = [["."] * width for _ in range(height)]
    for top, left, h, w in ((height // 5, width // 5, height // 10, width // 8),
                            (height // 2, width // 2, height // 8, width // 6),
                            (3 * height // 4, width // 6, height // 12, width // 4)):
        for r in range(top, min(top + h, height)):
            for c in range(left, min(left + w, width)):
                rows[r][c] = "#"
    wall = (2 * width) // 3
    for r in range(height):
        if not (height // 3 <= r < height // 3 + max(2, height // 20)):
            rows[r][wall] = "#"
    rows[0][0] = "R"
    return "\n".join("".join(r) for r in rows) + "\n"


def measure(name: str, args: list[str], tmp: Path) -> dict[str, object]:
    """Run the CLI with ``args`` in a child process; its peak RSS (MiB), exit status and wall time."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    with open(tmp / f"{name.replace(' ', '_')}.log", "wb") as log:
        pid = os.posix_spawn(sys.executable, [sys.executable, "-m", "pipeline.run", *args],
                             {**env, "PWD": str(tmp)}, file_actions=[(os.POSIX_SPAWN_DUP2, log.fileno(), 1),
                                                                     (os.POSIX_SPAWN_DUP2, log.fileno(), 2)])
        _, status, usage = os.wait4(pid, 0)
    text = (tmp / f"{name.replace(' ', '_')}.log").read_text(errors="replace")
    return {"case": name, "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
            "exit_status": os.waitstatus_to_exitcode(status), "wall_s": round(time.perf_counter() - t0, 1),
            "log_tail": text.strip().splitlines()[-1][:300] if text.strip() else ""}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small rooms (a smoke run)")
    parser.add_argument("--cases", nargs="*", default=["imports", "large", "batched"])
    opts = parser.parse_args()
    big, small, rows = (100, 32, 512) if opts.quick else (300, 64, 4096)
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        (tmp / "large.txt").write_text(room_text(big, big))
        (tmp / "small.txt").write_text(room_text(small, small))
        common = ["task=evaluate", "eval.planners=[zigzag,greedy]", f"tracking.uri=sqlite:///{tmp}/mlflow.db"]
        cases = {
            "imports": [*common, "eval.episodes=0"],
            "large": [*common, f"env.map={tmp / 'large.txt'}", f"hydra.run.dir={tmp / 'large'}"],
            "batched": [*common, f"env.map={tmp / 'small.txt'}", "env.start=random", f"eval.episodes={rows}",
                        "eval.pictures=false", f"hydra.run.dir={tmp / 'batched'}"],
        }
        labels = {"imports": "imports", "large": f"zigzag+greedy {big}x{big}",
                  "batched": f"zigzag+greedy {small}x{small} x{rows}"}
        for key in opts.cases:
            result = measure(labels[key], cases[key], tmp)
            if key == "large":
                result["target_mib"] = TARGET_300_MIB if big == 300 else None
                result["within_target"] = bool(big == 300 and result["peak_rss_mib"] <= TARGET_300_MIB)
            print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
