"""Planner ratios: the median over rooms of each planner's value over the reference's."""

from __future__ import annotations

import pytest

from benchmarks.planners.planner_ratios import ratios


def _row(room: str, planner: str, metres: float, turns: float, seconds: float) -> dict[str, str]:
    return {"map": room, "planner": planner, "distance_m": str(metres), "rotations": str(turns),
            "cleaning_time_s": str(seconds)}


def test_planner_ratios__medians_of_per_room_ratios_and_zero_references_left_out():
    rows = [_row("a", "ref", 10, 4, 100), _row("a", "x", 5, 8, 50),
            _row("b", "ref", 10, 0, 100), _row("b", "x", 20, 3, 300),
            _row("c", "ref", 10, 2, 100), _row("c", "x", 10, 2, 100)]
    out = ratios(rows, "ref")
    assert out["ref"] == {"distance_m": 1.0, "rotations": 1.0, "cleaning_time_s": 1.0}
    assert out["x"]["distance_m"] == 1.0 and out["x"]["cleaning_time_s"] == 1.0
    assert out["x"]["rotations"] == pytest.approx(1.5)  # rooms a (2.0) and c (1.0); b has no reference turns
    with pytest.raises(ValueError, match="reference: expected one of \\['ref', 'x'\\], got 'nope'"):
        ratios(rows, "nope")
