"""Each planner's distance, rotations and cleaning time over a reference planner's, room by room.

Reads the ``rooms.csv`` a suite evaluation writes (``task=evaluate env.map=suite:<name>``)
and prints, for each reference planner, the median over the rooms of every planner's
ratio to it (rooms where the reference's value is zero are left out of that ratio).

Usage: ``python benchmarks/planners/planner_ratios.py DIR/rooms.csv [--against boustrophedon tour]``.
"""

from __future__ import annotations

import argparse
import csv
import statistics
from collections import defaultdict
from pathlib import Path

KEYS = ("distance_m", "rotations", "cleaning_time_s")


def ratios(rows: list[dict[str, str]], reference: str) -> dict[str, dict[str, float]]:
    """``{planner: {key: median ratio to reference}}`` over the rooms both ran.

    Raises:
        ValueError: ``reference`` is not among the planners of ``rows``.
    """
    rooms: dict[str, dict[str, dict[str, str]]] = defaultdict(dict)
    for row in rows:
        rooms[row["map"]][row["planner"]] = row
    planners = list(dict.fromkeys(row["planner"] for row in rows))
    if reference not in planners:
        raise ValueError(f"reference: expected one of {planners}, got {reference!r}")
    out: dict[str, dict[str, float]] = {}
    for name in planners:
        out[name] = {}
        for key in KEYS:
            values = [float(r[name][key]) / float(r[reference][key]) for r in rooms.values()
                      if name in r and reference in r and float(r[reference][key]) > 0]
            out[name][key] = statistics.median(values) if values else float("nan")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rooms_csv", type=Path)
    parser.add_argument("--against", nargs="+", default=["boustrophedon", "tour"])
    args = parser.parse_args()
    with args.rooms_csv.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    for reference in args.against:
        print(f"against {reference}: median ratio of distance, rotations, cleaning time")
        for name, values in ratios(rows, reference).items():
            print(f"  {name:24s} " + "  ".join(f"{values[k]:.3f}" for k in KEYS))


if __name__ == "__main__":
    main()
