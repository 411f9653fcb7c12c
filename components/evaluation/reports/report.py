"""The evaluation's outputs: the ``results.json`` document, the terminal table, path pictures.

``results.json`` (a public contract; field names fixed)::

    {"map": ..., "height": H, "width": W, "free_tiles": F, "reachable_tiles": ...,
     "lower_bound_m": ..., "speed_mps": 0.3, "turn_s": 0.5,
     "planners": [{"planner": "zigzag", "episodes": K, "cleaned_all": ..., "coverage": ...,
                   "steps": ..., "distance_m": ..., "rotations": ..., "collisions": ...,
                   "revisits": ..., "capped": ..., "cleaning_time_s": ..., "paper_return": ...,
                   "t90_s": ..., "t99_s": ..., "t100_s": ..., "cleaning_time_vs_lane_tour": ...,
                   "path": [[row, col, heading], ...]}],
     "sensor": {"radius": null, "metric": "lidar"}}

``cleaning_time_s`` is ``distance_m / speed_mps + rotations * turn_s`` (the settings that
priced it are the document's ``speed_mps`` and ``turn_s``); ``paper_return`` is the env's
unshaped reward summed over the episode (see :class:`~components.evaluation.metrics.EpisodeMetrics`).
``t90_s``, ``t99_s``, ``t100_s``: the cleaning time until 90%, 99% and 100% of the reachable
tiles were clean (None: not reached). ``cleaning_time_vs_lane_tour``: the cleaning time over
the full-map ``lane_tour``'s on the same room (None without it); for an online planner with
a range sensor (``sensor``, radius None: the full map) that is the price of not knowing the room.

On the paper's room (``living20``) the table shows the paper's Table I beside ours.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from components.env.maps.grid_map import GridMap
from components.evaluation.metrics import CleaningTime
from components.evaluation.reports.aggregate import TOUR_REFERENCE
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


def time_info(time_model: CleaningTime | None = None) -> dict[str, float]:
    """The settings that price ``cleaning_time_s``: ``{"speed_mps": ..., "turn_s": ...}``."""
    time_model = CleaningTime() if time_model is None else time_model
    return {"speed_mps": float(time_model.speed_mps), "turn_s": float(time_model.turn_s)}


def sensor_info(radius: int | None, metric: str = "lidar") -> dict[str, object]:
    """What the robot knew of the room, for ``results.json``: the range sensor's radius (None: the full map)."""
    return {"radius": radius, "metric": metric}


def results_document(gmap: GridMap, results: Iterable[PlannerResult], label: str | None = None,
                     time_model: CleaningTime | None = None) -> dict[str, object]:
    """The ``results.json`` document of ``results`` on ``gmap`` (``label``: the map's name in it;
    ``time_model``: prices ``cleaning_time_s``, default :class:`CleaningTime`'s defaults)."""
    time_model = CleaningTime() if time_model is None else time_model
    doc = {**map_info(gmap, label), **time_info(time_model)}
    doc["planners"] = with_tour_ratio([r.summary(time_model) for r in results])
    return doc


def with_tour_ratio(planners: Sequence[Mapping[str, object]], reference: str = TOUR_REFERENCE) -> list[dict[str, object]]:
    """The planners' entries of one room with ``cleaning_time_vs_lane_tour`` added (before ``path``).

    The ratio is each planner's ``cleaning_time_s`` over ``reference``'s (the full-map lane
    tour); None when it did not run or took no time.
    """
    ref = next((p for p in planners if p["planner"] == reference), None)
    base = None if ref is None or not ref.get("cleaning_time_s") else float(ref["cleaning_time_s"])  # type: ignore[arg-type]
    out = []
    for p in planners:
        ratio = None if base is None else float(p["cleaning_time_s"]) / base  # type: ignore[arg-type]
        entry = {k: v for k, v in p.items() if k != "path"}
        entry["cleaning_time_vs_lane_tour"] = ratio
        if "path" in p:
            entry["path"] = p["path"]
        out.append(entry)
    return out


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
    """A PNG of each planner's path, ``out_dir/path_<planner>.png``; returns the files (with the
    document's range sensor, ``sensor``, the tiles never seen drawn in fog)."""
    from components.env.viewer import render_path_png  # matplotlib only when pictures are asked for

    files = []
    for p in doc["planners"]:
        steps = "steps" if p["episodes"] == 1 else f"mean of {p['episodes']} episodes, steps"
        metrics = {steps: round(p["steps"], 1), "distance_m": round(p["distance_m"], 1),
                   "rotations": round(p["rotations"], 1)}
        if p["coverage"] < 1:
            metrics["coverage"] = f"{100 * p['coverage']:.1f}%"
        title = f"{p['planner']} on {doc['map']} ({gmap.height}x{gmap.width})"
        sensor = doc.get("sensor") if isinstance(doc.get("sensor"), Mapping) else {}
        files.append(render_path_png(gmap, p["path"], Path(out_dir) / f"path_{p['planner']}.png",
                                     title=title, metrics=metrics, sensor_radius=sensor.get("radius"),
                                     sensor_metric=sensor.get("metric", "lidar")))
    return files


def table_lines(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A text table: the head, a rule, the rows; the first column left-aligned, the rest right."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(c.ljust(w) if i == 0 else c.rjust(w)  # noqa: E731
                                  for i, (c, w) in enumerate(zip(cells, widths)))
    return [fmt(head), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)]


def _opt(value: object) -> str:
    """A number of an optional field (documents written before it existed lack it)."""
    return "-" if value is None else f"{float(value):.1f}"  # type: ignore[arg-type]


def _ratio(value: object) -> str:
    return "-" if value is None else f"{float(value):.3f}x"  # type: ignore[arg-type]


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
    # The price-of-not-knowing column only where a lane tour was played to divide by.
    vs_tour = any(p.get("cleaning_time_vs_lane_tour") is not None for p in doc["planners"])
    head = ["planner", "episodes", "cleaned", "coverage", "of floor", "steps", "distance m", "vs bound",
            "rotations", "collisions", "revisits", "capped", "time s", "return", "T90 s", "T99 s"]
    head += ["vs lane_tour"] if vs_tour else []
    if paper:
        head += ["paper m", "paper rot"]
    rows: list[Sequence[str]] = []
    for p in doc["planners"]:
        row = [p["planner"], str(p["episodes"]), f"{100 * p['cleaned_all']:.0f}%", f"{100 * p['coverage']:.1f}%",
               f"{100 * p['coverage'] * floor:.1f}%", f"{p['steps']:.1f}", f"{p['distance_m']:.1f}",
               _gap(p["distance_m"], doc["lower_bound_m"]),
               f"{p['rotations']:.1f}", f"{p['collisions']:.1f}", f"{p['revisits']:.1f}", str(p["capped"]),
               _opt(p.get("cleaning_time_s")), _opt(p.get("paper_return")), _opt(p.get("t90_s")),
               _opt(p.get("t99_s"))]
        row += [_ratio(p.get("cleaning_time_vs_lane_tour"))] if vs_tour else []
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
    if "speed_mps" in doc:
        lines.append(f"time s: cleaning time, distance / {doc['speed_mps']:g} m/s + rotations x {doc['turn_s']:g} s "
                     "per 45 degrees (eval.speed_mps, eval.turn_s); return: the env's unshaped reward summed "
                     "over the episode, as Moon et al. score it (0 is perfect); T90/T99 s: the time until 90%/99% "
                     "of the reachable tiles were clean"
                     + ("; vs lane_tour: time over the full-map lane tour's" if vs_tour else ""))
    sensor = doc.get("sensor")
    if isinstance(sensor, Mapping) and sensor.get("radius") is not None:
        lines.append(f"range sensor: radius {sensor['radius']} ({sensor.get('metric', 'lidar')}); planners that see only "
                     "what it showed (frontier, bastar, lane_replan) are online, the others read the whole map"
                     + (": an online planner's 'vs lane_tour' is the price of not knowing the room" if vs_tour else ""))
    if paper:
        lines.append("paper: Table I of the paper, its own 20x20 room (Random / Zigzag / ALL(PPO)); "
                     "ours is the built-in living20")
    return "\n".join(lines)
