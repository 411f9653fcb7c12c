"""benchmarks/planners/policy_quality.py: the RL stage's paired comparison with its clone, and a real run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.planners import policy_quality

ROOT = Path(__file__).resolve().parents[2]


def _entry(name: str, metres: float, turns: int, seconds: float, ret: float, cleaned: int = 1) -> dict:
    return {"planner": name, "cleaned_all": cleaned, "distance_m": metres, "rotations": turns,
            "cleaning_time_s": seconds, "paper_return": ret}


def test_policy_quality__rl_stage_pairs_each_room_with_its_clone():
    doc = {"rooms": [
        {"map": "a", "planners": [_entry("rl", 90.0, 10, 95.0, -8.0), _entry("bc", 100.0, 20, 100.0, -10.0)]},
        {"map": "b", "planners": [_entry("rl", 48.0, 30, 49.0, -12.0), _entry("bc", 50.0, 20, 50.0, -10.0)]},
        {"map": "c", "planners": [_entry("rl", 10.0, 1, 1.0, -1.0, cleaned=0), _entry("bc", 50.0, 20, 50.0, -10.0)]},
    ]}
    [line] = policy_quality.rl_stage_lines(doc, [("rl", "bc")], "suite:x")
    assert line["distance_vs_clone_median"] == pytest.approx((0.9 + 0.96) / 2)  # room c: not cleaned, left out
    assert line["rotations_vs_clone_median"] == pytest.approx((0.5 + 1.5) / 2)
    assert line["cleaning_time_vs_clone_median"] == pytest.approx((0.95 + 0.98) / 2)
    assert line["paper_cost_vs_clone_median"] == pytest.approx((0.8 + 1.2) / 2)
    assert line["targets"] == {"cleaning_time_vs_clone_median<=0.97": True}


def test_policy_quality__clones_must_match_the_checkpoints():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "planners" / "policy_quality.py"), "--shipped", "",
                          "--checkpoints", "a.pt", "b.pt", "--clones", "c.pt"], capture_output=True, text=True,
                         cwd=ROOT)
    assert out.returncode == 2 and "one clone per checkpoint" in out.stderr


def test_policy_quality__shipped_cleaner_against_itself_on_the_smoke_suite():
    shipped = ROOT / "components" / "policies" / "cleaner.pt"
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "planners" / "policy_quality.py"), "--shipped", "",
                          "--suite", "smoke", "--max-rooms", "2", "--checkpoints", str(shipped), "--clones", str(shipped)],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [json.loads(line) for line in out.stdout.splitlines()]
    [pair] = [ln for ln in lines if "rl_stage" in ln]
    assert pair["cleaning_time_vs_clone_median"] == pytest.approx(1.0)  # the same weights, the same paths
    assert pair["targets"]["cleaning_time_vs_clone_median<=0.97"] is False
