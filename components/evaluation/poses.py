"""A planner's path as poses a robot can follow: ``path.csv`` and ``path.yaml`` in the map's frame.

Each state ``(row, col, heading)`` of a path (the start first, then the state after each
step) becomes a pose: the tile's centre ``x``, ``y`` in metres and the heading ``theta`` in
radians (the robot's heading after that step), in the frame of
:class:`~components.env.maps.frame.MapFrame`.

``path.csv``: the header ``step,x,y,theta,row,col``, one line a state (``step`` 0 is the
start); with a range sensor (``seen`` given to :func:`path_poses`, from :func:`seen_counts`)
a last column ``seen``: how many tiles the robot knew of at that pose, so a follower can
tell the poses planned on what was seen. ``path.yaml``, for a ROS node to load::

    frame_id: map
    map: docs/maps/flat.yaml
    planner: boustrophedon
    tile_size_m: 0.5
    poses:
    - {x: 0.25, y: 6.25, theta: 0.0}
    - ...
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from components.env.constants import UNKNOWN
from components.env.maps.frame import MapFrame
from components.env.maps.grid_map import GridMap
from components.env.sensor.replay import known_along_path

PATH_CSV, PATH_YAML = "path.csv", "path.yaml"
#: Columns of ``path.csv``, in order.
POSE_FIELDS: tuple[str, ...] = ("step", "x", "y", "theta", "row", "col")
#: Decimals of the metres and radians written (micrometres, microradians).
DECIMALS = 6


def seen_counts(gmap: GridMap, path: Sequence[Sequence[int]], radius: int, metric: str = "lidar") -> list[int]:
    """The tiles known (seen, or bumped into) after each state of ``path`` with a range sensor."""
    known = known_along_path(gmap, path, radius, metric)
    return [int(n) for n in (known != UNKNOWN).sum(axis=(1, 2))]


def path_poses(path: Iterable[Sequence[int]], frame: MapFrame,
               seen: Sequence[int] | None = None) -> list[dict[str, float | int]]:
    """One pose a state of ``path`` (``[row, col, heading]``, start first): :data:`POSE_FIELDS`,
    and ``seen`` (one count a state, :func:`seen_counts`) when given.

    Raises:
        ValueError: a state that is not ``[row, col, heading]``, a heading outside 0..7, or a
            ``seen`` of another length than the path.
    """
    poses: list[dict[str, float | int]] = []
    for step, state in enumerate(path):
        if len(state) != 3:
            raise ValueError(f"path[{step}]: expected [row, col, heading], got {list(state)!r}")
        row, col, heading = (int(v) for v in state)
        x, y, theta = frame.pose(row, col, heading)
        poses.append({"step": step, "x": round(x, DECIMALS), "y": round(y, DECIMALS),
                      "theta": round(theta, DECIMALS), "row": row, "col": col})
    if seen is not None:
        if len(seen) != len(poses):
            raise ValueError(f"seen: expected one count a state ({len(poses)}), got {len(seen)}")
        for pose, n in zip(poses, seen):
            pose["seen"] = int(n)
    return poses


def number(value: float) -> str:
    """``value`` in fixed-point notation, :data:`DECIMALS` at most (``1e-06`` would be text to YAML 1.1)."""
    text = f"{float(value):.{DECIMALS}f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text == "-0.0" else text


def write_path_csv(poses: Sequence[Mapping[str, float | int]], out_dir: str | Path) -> Path:
    """``out_dir/path.csv`` (folders created); returns the file."""
    out = Path(out_dir) / PATH_CSV
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="", encoding="utf-8") as fh:
        fields = [*POSE_FIELDS, *(["seen"] if poses and "seen" in poses[0] else [])]
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows({k: number(p[k]) if k in ("x", "y", "theta") else p[k] for k in fields} for p in poses)
    return out


def _scalar(value: object) -> str:
    import yaml

    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def write_path_yaml(poses: Sequence[Mapping[str, float | int]], out_dir: str | Path, frame: MapFrame,
                    meta: Mapping[str, object] | None = None) -> Path:
    """``out_dir/path.yaml``: ``frame_id``, ``meta``'s keys (e.g. ``map``, ``planner``), ``tile_size_m``
    and ``poses``, a list of ``{x, y, theta}`` (one flow mapping a line); returns the file."""
    out = Path(out_dir) / PATH_YAML
    out.parent.mkdir(parents=True, exist_ok=True)
    head = {"frame_id": frame.frame_id, **(meta or {}), "tile_size_m": frame.tile_size_m}
    lines = [f"{key}: {_scalar(value)}" for key, value in head.items()]
    lines.append("poses:" if poses else "poses: []")
    lines += [f"- {{x: {number(p['x'])}, y: {number(p['y'])}, theta: {number(p['theta'])}}}" for p in poses]
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out
