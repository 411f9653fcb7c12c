"""``task=plan``: one planner's path on a map file, as poses a robot can follow.

``python -m pipeline.run task=plan env.map=docs/maps/flat.yaml plan.planner=boustrophedon
hydra.run.dir=DIR`` plays one episode of ``plan.planner`` (a name of the planner registry,
``pipeline/conf/planners/registry.yaml``) from the map's start and writes its path as
poses in the map's frame to ``DIR/path.csv`` and ``DIR/path.yaml``
(:mod:`components.evaluation.poses`): the tile centres in metres and the heading after
each step in radians. A ROS map's poses use its YAML's ``origin`` and ``resolution`` (``y``
up the image); other maps' the top-left corner, ``x`` east and ``y`` north
(:mod:`components.env.maps.frame`, ``docs/maps.md``). With a range sensor
(``env.sensor.radius``) a last column ``seen`` counts the tiles known at each pose.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from components.env.maps.frame import MapFrame, grid_frame
from components.env.maps.rooms import BUILTIN_ROOMS
from components.env.maps.rosmap import ros_frame
from components.evaluation.metrics import summarize
from components.evaluation.poses import path_poses, seen_counts, write_path_csv, write_path_yaml
from components.evaluation.runner import evaluate_planner
from pipeline.build import base_env, check_planners_fit
from pipeline.runs.outputs import output_dir
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import Settings

log = logging.getLogger(__name__)
#: Map files whose frame is the ROS map's own (origin and resolution); others' is the top-left corner.
ROS_SUFFIXES = (".yaml", ".yml")


def plan_task(settings: Settings) -> dict[str, object]:
    """The ``task=plan`` entry point (``pipeline/conf/task/plan.yaml``): writes the poses, returns a summary."""
    name, spec = settings.plan.planner, settings.env.map
    gmap = settings.room or settings.env.room()
    frame = map_frame(spec)
    max_steps = episode_cap(settings.eval, settings.env, gmap)
    planner = settings.planners.build([name])[name]
    log.info("plan %s on %s: cap %d steps", name, spec, max_steps)
    make_env = lambda n: base_env(settings.env, gmap, n_envs=n, max_steps=max_steps, seed=settings.seed)  # noqa: E731
    check_planners_fit({name: planner}, make_env(1), "plan.planner")
    result = evaluate_planner(planner, make_env, 1, name=name)
    summary = summarize(name, result.episodes, result.path, settings.eval.time)
    path, radius = summary["path"], settings.env.sensor_radius
    seen = None if radius is None else seen_counts(gmap, path, radius, settings.env.sensor_metric)  # type: ignore[arg-type]
    poses = path_poses(path, frame, seen)  # type: ignore[arg-type]
    out = output_dir()
    files = [write_path_csv(poses, out), write_path_yaml(poses, out, frame, {"map": spec, "planner": name})]
    coverage = 100 * float(summary["coverage"])  # type: ignore[arg-type]
    print(f"plan: {name} on {spec}: {len(poses)} poses ({summary['steps']:.0f} steps), "
          f"{summary['distance_m']:.1f} m, {summary['rotations']:.0f} rotations, cleaning time "
          f"{summary['cleaning_time_s']:.1f} s, coverage {coverage:.1f}%{_of_floor(gmap)}, "
          f"{summary['collisions']:.0f} collisions")
    print(describe_frame(frame, spec))
    print(f"wrote {files[0]} and {files[1]}")
    if summary["cleaned_all"] != 1:
        cut = f", cut at the cap of {max_steps} steps" if summary["capped"] else ""
        print(f"warning: {name} left {spec} partly dirty (coverage {coverage:.1f}%{cut}); the path is written as "
              "it went", file=sys.stderr)
    return {**{k: v for k, v in summary.items() if k != "path"}, "map": spec, "poses": len(poses),
            "files": [str(f) for f in files]}


def _of_floor(gmap) -> str:
    """What coverage counts when the start cannot reach the whole floor (as task=evaluate's table says)."""
    if gmap.reachable_tiles == gmap.free_tiles:
        return ""
    reached = "the 1 tile" if gmap.reachable_tiles == 1 else f"the {gmap.reachable_tiles} tiles"
    return (f" of {reached} the start {tuple(gmap.start)} reaches "
            f"({100 * gmap.reachable_share:.1f}% of the {gmap.free_tiles} free tiles)")


def is_ros_map(spec: str) -> bool:
    return spec not in BUILTIN_ROOMS and Path(spec).suffix.lower() in ROS_SUFFIXES


def map_frame(spec: str) -> MapFrame:
    """The frame of ``env.map``'s poses: a ROS map's own, else the top-left corner (0.5 m tiles)."""
    return ros_frame(spec) if is_ros_map(spec) else grid_frame()


def describe_frame(frame: MapFrame, spec: str) -> str:
    """One line: where the frame's origin is and which way its axes point."""
    if is_ros_map(spec):
        return (f"frame {frame.frame_id}: the ROS map's origin ({frame.origin_x:g}, {frame.origin_y:g}, yaw "
                f"{frame.yaw:g}) at the image's bottom-left corner, x along its columns, y up its rows; "
                f"tile centres of {frame.tile_size_m:g} m tiles; theta counter-clockwise from x")
    return (f"frame {frame.frame_id}: origin at the map's top-left corner, x east (columns), y north (towards "
            f"row 0, so y < 0); tile centres of {frame.tile_size_m:g} m tiles; theta counter-clockwise from x")


__all__ = ["describe_frame", "map_frame", "plan_task"]
