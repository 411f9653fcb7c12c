"""The evaluation's outputs: the ``results.json`` document, the terminal table, path pictures.

``results.json`` (a public contract; field names fixed)::

    {"map": ..., "height": H, "width": W, "free_tiles": F, "reachable_tiles": ...,
     "lower_bound_m": ...,
     "planners": [{"planner": "zigzag", "episodes": K, "cleaned_all": ..., "coverage": ...,
                   "steps": ..., "distance_m": ..., "rotations": ..., "collisions": ...,
                   "revisits": ..., "capped": ..., "path": [[row, col, heading], ...]}]}

On the paper's room (``living20``) the table shows the paper's Table I beside ours.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from components.env.maps.grid_map import GridMap
from components.evaluation.runner import PlannerResult

#: The room the paper's Table I was measured on (our stand-in for its Fig. 11a).
PAPER_MAP = "living20"
#: The paper's Table I (20x20 room): our planner name -> (paper's label, distance m, rotations).
PAPER_TABLE_I: dict[str, tuple[str, float, int]] = {
    "random": ("Random", 33830.1, 24847),
    "zigzag": ("Zigzag", 201.0, 172),
    "policy": ("ALL(PPO)", 194.0, 162),
}
RESULTS_FILE = "results.json"


def map_info(gmap: GridMap, label: str | None = None) -> dict[str, object]:
    """The map part of ``results.json``."""
    if not isinstance(gmap, GridMap):
        raise TypeError(f"gmap: expected a GridMap, got {type(gmap).__name__}")
    return {"map": label if label is not None else gmap.name, "height": gmap.height, "width": gmap.width,
            "free_tiles": gmap.free_tiles, "reachable_tiles": gmap.reachable_tiles,
            "lower_bound_m": gmap.lower_bound_m}


def results_document(gmap: GridMap, results: Iterable[PlannerResult], label: str | None = None) -> dict[str, object]:
    """The ``results.json`` document of ``results`` on ``gmap`` (``label``: the map's name in it)."""
    doc = map_info(gmap, label)
    doc["planners"] = [r.summary() for r in results]
    return doc


def dumps(doc: Mapping[str, object]) -> str:
    """``doc`` as indented JSON with each path on one line (paths can be thousands of states)."""
    planners = doc.get("planners", [])
    slim = dict(doc, planners=[dict(p, path=f"@@PATH{i}@@") for i, p in enumerate(planners)])
    text = json.dumps(slim, indent=2)
    for i, p in enumerate(planners):
        text = text.replace(f'"@@PATH{i}@@"', json.dumps(p["path"], separators=(",", ":")))
    return text + "\n"


def write_results(doc: Mapping[str, object], out_dir: str | Path) -> Path:
    """Write ``doc`` as ``out_dir/results.json`` (folders created); returns the file."""
    out = Path(out_dir) / RESULTS_FILE
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(dumps(doc), encoding="utf-8")
    return out


def write_pictures(gmap: GridMap, doc: Mapping[str, object], out_dir: str | Path) -> list[Path]:
    """A PNG of each planner's path, ``out_dir/path_<planner>.png``; returns the files."""
    from components.env.viewer import render_path_png  # matplotlib only when pictures are asked for

    files = []
    for p in doc["planners"]:
        steps = "steps" if p["episodes"] == 1 else f"mean of {p['episodes']} episodes, steps"
        metrics = {steps: round(p["steps"], 1), "distance_m": round(p["distance_m"], 1),
                   "rotations": round(p["rotations"], 1)}
        if p["coverage"] < 1:
            metrics["coverage"] = f"{100 * p['coverage']:.1f}%"
        title = f"{p['planner']} on {doc['map']} ({gmap.height}x{gmap.width})"
        files.append(render_path_png(gmap, p["path"], Path(out_dir) / f"path_{p['planner']}.png",
                                     title=title, metrics=metrics))
    return files


def table_lines(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A text table: the head, a rule, the rows; the first column left-aligned, the rest right."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(c.ljust(w) if i == 0 else c.rjust(w)  # noqa: E731
                                  for i, (c, w) in enumerate(zip(cells, widths)))
    return [fmt(head), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)]


def _gap(distance: float, bound: float) -> str:
    return f"{100 * (distance - bound) / bound:+.1f}%" if bound > 0 else "-"


def format_table(doc: Mapping[str, object], paper: bool | None = None) -> str:
    """The terminal table of a ``results.json`` document.

    Args:
        doc: the document.
        paper: add the paper's Table I columns; default: when the map is ``living20``.
    """
    paper = doc["map"] == PAPER_MAP if paper is None else paper
    # coverage counts reachable tiles; "of floor" says what that is of the whole free floor
    # (a start in a pocket reports 100% coverage of a sliver of the room).
    floor = doc["reachable_tiles"] / doc["free_tiles"] if doc["free_tiles"] else 1.0
    head = ["planner", "episodes", "cleaned", "coverage", "of floor", "steps", "distance m", "vs bound",
            "rotations", "collisions", "revisits", "capped"]
    if paper:
        head += ["paper m", "paper rot"]
    rows: list[Sequence[str]] = []
    for p in doc["planners"]:
        row = [p["planner"], str(p["episodes"]), f"{100 * p['cleaned_all']:.0f}%", f"{100 * p['coverage']:.1f}%",
               f"{100 * p['coverage'] * floor:.1f}%", f"{p['steps']:.1f}", f"{p['distance_m']:.1f}",
               _gap(p["distance_m"], doc["lower_bound_m"]),
               f"{p['rotations']:.1f}", f"{p['collisions']:.1f}", f"{p['revisits']:.1f}", str(p["capped"])]
        if paper:
            ref = PAPER_TABLE_I.get(p["planner"])
            row += [f"{ref[1]:.1f}", str(ref[2])] if ref else ["", ""]
        rows.append(row)
    title = (f"{doc['map']}: {doc['height']}x{doc['width']} tiles, {doc['reachable_tiles']} reachable of "
             f"{doc['free_tiles']} free, lower bound {doc['lower_bound_m']:.1f} m")
    lines = [title, *table_lines(head, rows)]
    if doc["reachable_tiles"] < doc["free_tiles"]:
        lines.append(f"coverage counts the {doc['reachable_tiles']} tiles the start reaches, {100 * floor:.1f}% "
                     f"of the {doc['free_tiles']} free tiles; 'of floor' is the share of all free tiles cleaned")
    if paper:
        lines.append("paper: Table I of the paper, its own 20x20 room (Random / Zigzag / ALL(PPO)); "
                     "ours is the built-in living20")
    return "\n".join(lines)
