"""A tiny ``benchmarks/vs_peers.py`` run through its command line (slow; needs the extra ``peers``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_vs_peers__tiny_run_prints_a_row_per_trainer_and_the_ratios(tmp_path):
    pytest.importorskip("stable_baselines3")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "vs_peers.py"), "--tiny", "--seeds", "0"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    runs = [r for r in rows if "trainer" in r]
    assert {(r["trainer"], r["env"]) for r in runs} == {("this", "default"), ("sb3", "transforms")}
    assert all(r["frames_per_s"] > 0 for r in runs)
    summary = rows[-1]
    assert summary["bench"] == "vs_peers" and summary["task"] == "empty5x5"
    assert summary["frames_per_s_vs_sb3_best"] == pytest.approx(
        summary["this"]["frames_per_s"] / summary["sb3_best_frames_per_s"], rel=1e-2)
    assert {"solve_time_vs_sb3_best", "sb3_best_seconds_to_solve"} <= set(summary)
