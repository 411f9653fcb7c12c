"""The online planners through ``python -m pipeline.run`` with a range sensor: evaluate, plan and watch."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from matplotlib.colors import to_rgb
from PIL import Image

from cli_inprocess import run_cli
from components.env.constants import UNKNOWN
from components.env.env import CleaningEnv
from components.env.maps.loader import load_map
from components.env.sensor.replay import known_along_path
from components.env.viewer_image import COLORS
from components.evaluation.runner import run_episodes
from components.evaluation.watch_window import tk_layout
from components.planners.online.frontier import FrontierPlanner

ROOT = Path(__file__).resolve().parents[2]
ONLINE = ["frontier", "bastar", "lane_replan"]
# 6x9, not square: two rooms joined by a door at (2, 4); the east room is out of sight at the start.
ROOM = "....#....\n....#....\n.........\n....#....\n....#.#..\n....#....\n"


def test_cli__evaluate_a_suite_with_a_sensor_reports_the_price_of_not_knowing(tmp_path):
    run = tmp_path / "run"
    code, err = run_cli(["task=evaluate", "env.map=suite:smoke", "env.sensor.radius=4", "eval.batched=true",
                         f"eval.planners=[{','.join(ONLINE)},lane_tour]", "eval.pictures=false",
                         f"hydra.run.dir={run}", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"], ROOT)
    assert code == 0, err[-3000:]
    doc = json.loads((run / "results.json").read_text())
    assert doc["sensor"] == {"radius": 4, "metric": "lidar"}
    aggregates = {a["planner"]: a for a in doc["aggregates"]}
    for name in ONLINE:
        a = aggregates[name]
        assert a["rooms_cleaned"] == a["rooms"] == len(doc["rooms"]) and a["collisions"] == 0 and a["capped"] == 0
        assert a["t90_s_median"] <= a["t99_s_median"] <= a["t100_s_median"]
    for room in doc["rooms"]:
        by = {p["planner"]: p for p in room["planners"]}
        tour = by["lane_tour"]["cleaning_time_s"]
        assert by["lane_tour"]["cleaning_time_vs_lane_tour"] == 1.0
        for name in ONLINE:
            p = by[name]
            assert abs(p["cleaning_time_vs_lane_tour"] - p["cleaning_time_s"] / tour) < 1e-9
            assert p["t90_s"] <= p["t99_s"] <= p["t100_s"] == p["cleaning_time_s"]


def test_cli__plan_with_a_sensor_writes_the_tiles_known_at_each_pose(tmp_path):
    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    run = tmp_path / "run"
    code, err = run_cli(["task=plan", f"env.map={room}", "env.sensor.radius=1", "plan.planner=frontier",
                         f"hydra.run.dir={run}"], ROOT)
    assert code == 0, err[-3000:]
    with (run / "path.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    gmap = load_map(str(room))
    _, path = run_episodes(FrontierPlanner(), CleaningEnv(gmap, 1, max_steps=500, sensor_radius=1))
    known = known_along_path(gmap, [tuple(int(v) for v in s) for s in path], 1)
    assert [(int(r["row"]), int(r["col"])) for r in rows] == [(int(s[0]), int(s[1])) for s in path]
    assert [int(r["seen"]) for r in rows] == [int((k != UNKNOWN).sum()) for k in known]
    assert int(rows[0]["seen"]) < int(rows[-1]["seen"])  # the east room came into view on the way


def test_cli__watch_with_a_sensor_draws_the_tiles_not_seen_yet_in_fog(tmp_path, xvfb_display):
    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    shot, steps = tmp_path / "shot.png", 6
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"} | {"DISPLAY": xvfb_display}
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", "task=watch", f"hydra.run.dir={tmp_path / 'run'}",
                           f"env.map={room}", "env.sensor.radius=1", "watch.planner=frontier",
                           f"watch.stop_after={steps}", f"watch.screenshot={shot}", "watch.fps=960"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    gmap = load_map(str(room))
    _, path = run_episodes(FrontierPlanner(), CleaningEnv(gmap, 1, max_steps=500, sensor_radius=1))
    unknown = known_along_path(gmap, [tuple(int(v) for v in s) for s in path[:steps + 1]], 1)[-1] == UNKNOWN
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    lay = tk_layout(gmap.shape)
    fog = tuple(round(255 * v) for v in to_rgb(COLORS["unknown"]))
    drawn = {(r, c) for r in range(gmap.height) for c in range(gmap.width)
             if tuple(int(v) for v in pixels[lay.tile_centre(r, c)[::-1]]) == fog}
    assert unknown.any() and drawn == {tuple(t) for t in np.argwhere(unknown)}
