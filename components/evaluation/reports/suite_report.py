"""A suite evaluation's outputs: ``results.json``, ``rooms.csv`` and the aggregate table.

``results.json`` of ``task=evaluate env.map=suite:<name>`` (a public contract)::

    {"suite": "test", "episodes": K, "planners": ["zigzag", ...],
     "aggregates": [{"planner": "zigzag", "rooms": ..., "rooms_cleaned": ..., ...}],
     "rooms": [{"map": "gen-1000000000-17x23", "height": ..., "width": ..., "free_tiles": ...,
                "reachable_tiles": ..., "lower_bound_m": ..., "max_steps": ...,
                "planners": [{"planner": "zigzag", "episodes": K, "cleaned_all": ..., ...}]}],
     "notes": ["..."]}

Each room is the single-map document (see :mod:`components.evaluation.reports.report`) plus its
episode cap ``max_steps``, without the planners' ``path`` (108 rooms x 5 planners of
paths would be tens of megabytes). The aggregates' fields are
:data:`~components.evaluation.reports.aggregate.AGGREGATE_FIELDS`. ``rooms.csv`` holds one row
per room and planner (its columns include each planner's ``cleaning_time_s`` and
``paper_return``); the suite's document also names the settings that priced the cleaning
time (``speed_mps``, ``turn_s``).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from components.evaluation.reports.aggregate import RATIOS
from components.evaluation.reports.report import RESULTS_FILE, table_lines

ROOMS_CSV = "rooms.csv"
_ROOM_FIELDS = ("map", "height", "width", "reachable_tiles", "lower_bound_m", "max_steps")
_LABELS = {"distance_vs_bound": "dist/bound", "distance_vs_zigzag": "dist/zigzag",
           "rotations_vs_zigzag": "rot/zigzag", "distance_vs_best_classical": "dist/best",
           "cleaning_time_vs_zigzag": "time/zigzag", "cleaning_time_vs_lane_tour": "time/lane_tour"}


def slim_room(doc: Mapping[str, object], max_steps: int) -> dict[str, object]:
    """A room's ``results.json`` document for a suite: its cap added, the paths left out."""
    planners = [{k: v for k, v in p.items() if k != "path"} for p in doc["planners"]]  # type: ignore[union-attr]
    return {**{k: v for k, v in doc.items() if k != "planners"}, "max_steps": int(max_steps), "planners": planners}


def write_suite_results(doc: Mapping[str, object], out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``out_dir/results.json`` and ``out_dir/rooms.csv`` (folders created); returns both."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = out / RESULTS_FILE
    results.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    rooms: Sequence[Mapping[str, object]] = doc["rooms"]  # type: ignore[assignment]
    planner_fields = [k for k in (rooms[0]["planners"][0] if rooms else {}) if k != "path"]  # type: ignore[index]
    table = out / ROOMS_CSV
    with table.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow([*_ROOM_FIELDS, *planner_fields])
        for room in rooms:
            for p in room["planners"]:  # type: ignore[union-attr]
                writer.writerow([*(room[k] for k in _ROOM_FIELDS), *(p[k] for k in planner_fields)])
    return results, table


def _num(value: object) -> str:
    return "-" if value is None else f"{value:.3f}"


def _share(value: object) -> str:
    return "-" if value is None else f"{100 * float(value):.1f}%"  # type: ignore[arg-type]


def suite_markdown(doc: Mapping[str, object]) -> str:
    """The aggregate table as Markdown (a suite run's description): each planner once, the numbers
    rounded (ratios ``median / p90`` to 3 decimals), the cleaning-time prices and the notes below."""
    head = ["planner", "rooms", "cleaned", "capped", "collisions", "coverage",
            *(f"{_LABELS[r]} median / p90" for r in RATIOS)]
    rows = [[str(a["planner"]), str(a["rooms"]), str(a["rooms_cleaned"]), str(a["capped"]), str(a["collisions"]),
             _share(a.get("coverage_mean")),
             *(f"{_num(a[f'{r}_median'])} / {_num(a[f'{r}_p90'])}" for r in RATIOS)]
            for a in doc["aggregates"]]  # type: ignore[union-attr]
    rooms: Sequence[object] = doc["rooms"]  # type: ignore[assignment]
    lines = [f"### suite:{doc['suite']}: {len(rooms)} rooms, {doc['episodes']} episode(s) a room and planner", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows), ""]
    lines.append("cleaned: rooms where every episode cleaned every reachable tile; capped: episodes cut at the "
                 "room's cap; ratios over the rooms: distance over the room's lower bound, distance, rotations and "
                 "cleaning time over Zigzag's in the same room, distance over the best classical planner's.")
    if "speed_mps" in doc:
        lines.append(f"Cleaning time: distance / {doc['speed_mps']:g} m/s + rotations x {doc['turn_s']:g} s per "
                     "45 degrees.")
    lines += [str(n) for n in doc.get("notes", [])]  # type: ignore[union-attr]
    return "\n".join(lines) + "\n"


def format_suite_table(doc: Mapping[str, object]) -> str:
    """The terminal table of a suite's aggregates (ratios as ``median / p90``)."""
    head = ["planner", "rooms", "cleaned", "capped", "collisions", *(f"{_LABELS[r]} med/p90" for r in RATIOS)]
    rows = [[str(a["planner"]), str(a["rooms"]), str(a["rooms_cleaned"]), str(a["capped"]), str(a["collisions"]),
             *(f"{_num(a[f'{r}_median'])} / {_num(a[f'{r}_p90'])}" for r in RATIOS)]
            for a in doc["aggregates"]]  # type: ignore[union-attr]
    rooms: Sequence[object] = doc["rooms"]  # type: ignore[assignment]
    title = f"suite:{doc['suite']}: {len(rooms)} rooms, {doc['episodes']} episode(s) a room and planner"
    if "speed_mps" in doc:
        title += (f"; time: distance / {doc['speed_mps']:g} m/s + rotations x {doc['turn_s']:g} s per 45 degrees "
                  "(eval.speed_mps, eval.turn_s)")
    return "\n".join([title, *table_lines(head, rows), *(str(n) for n in doc.get("notes", []))])  # type: ignore[union-attr]
