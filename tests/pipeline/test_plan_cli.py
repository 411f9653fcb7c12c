"""Issue 18, point 4: ``task=plan`` writes a path a robot can follow, as poses in the map's frame."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli_inprocess import assert_one_line_error, run_cli
from components.env.maps.rosmap import read_rosmap
from pipeline.settings.command_line import check_group_choices, check_overrides

ROOT = Path(__file__).resolve().parents[2]
FREE, OCCUPIED, UNKNOWN = 254, 0, 205
RES, ORIGIN = 0.05, (-3.2, 1.7)
#: 47 x 63 pixels at 0.05 m: 10 x 10 pixels a tile, 5 x 7 tiles, the last row and column
#: partly outside the image (so obstacles): 4 x 6 tiles of floor, less the blocks below.
HEIGHT_PX, WIDTH_PX = 47, 63


def _ros_map(folder: Path) -> tuple[Path, np.ndarray]:
    pixels = np.full((HEIGHT_PX, WIDTH_PX), FREE, dtype=np.uint8)
    pixels[12:18, 25:29] = OCCUPIED  # tile (1, 2)
    pixels[33, 47] = UNKNOWN  # tile (3, 4)
    pixels[0:10, 50:60] = OCCUPIED  # tile (0, 5)
    (folder / "lab.pgm").write_bytes(b"P5\n# test\n%d %d\n255\n" % (WIDTH_PX, HEIGHT_PX) + pixels.tobytes())
    yaml_path = folder / "lab.yaml"
    yaml_path.write_text(f"image: lab.pgm\nresolution: {RES}\norigin: [{ORIGIN[0]}, {ORIGIN[1]}, 0.0]\n"
                         "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n", encoding="utf-8")
    return yaml_path, pixels


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_plan__a_ros_map_round_trips_every_pose_on_a_free_pixel(tmp_path):
    yaml_path, pixels = _ros_map(tmp_path)
    env = dict(os.environ, CLEANING_ROBOTS_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", "task=plan", f"env.map={yaml_path}",
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    run = tmp_path / "run"
    assert f"wrote {run / 'path.csv'} and {run / 'path.yaml'}" in proc.stdout
    assert "plan: cleaner on" in proc.stdout and "origin (-3.2, 1.7" in proc.stdout  # the default planner
    rows = _csv(run / "path.csv")
    assert list(rows[0]) == ["step", "x", "y", "theta", "row", "col"]
    doc = yaml.safe_load((run / "path.yaml").read_text())
    assert doc["frame_id"] == "map" and doc["planner"] == "cleaner" and doc["tile_size_m"] == 0.5
    assert doc["poses"] == [{"x": float(r["x"]), "y": float(r["y"]), "theta": float(r["theta"])} for r in rows]
    gmap = read_rosmap(yaml_path)
    assert [int(r["step"]) for r in rows] == list(range(len(rows)))
    # The first pose is the map's start, facing its heading (east: theta 0).
    assert (int(rows[0]["row"]), int(rows[0]["col"])) == gmap.start and float(rows[0]["theta"]) == 0.0
    top = HEIGHT_PX * RES
    for r in rows:
        x, y, row, col = float(r["x"]), float(r["y"]), int(r["row"]), int(r["col"])
        # The tile's centre in metres: x from the origin along the columns, y up the image.
        assert x == pytest.approx(ORIGIN[0] + (col + 0.5) * 0.5, abs=1e-6)
        assert y == pytest.approx(ORIGIN[1] + top - (row + 0.5) * 0.5, abs=1e-6)
        assert not gmap.obstacles[row, col]
        # The pixel under the pose, and every pixel within 0.2 m of it, is free in the original image.
        for dx in (-0.2, 0.0, 0.2):
            for dy in (-0.2, 0.0, 0.2):
                px_col = math.floor((x + dx - ORIGIN[0]) / RES + 1e-9)
                px_row = HEIGHT_PX - 1 - math.floor((y + dy - ORIGIN[1]) / RES + 1e-9)
                assert 0 <= px_row < HEIGHT_PX and 0 <= px_col < WIDTH_PX, (r, dx, dy)
                assert pixels[px_row, px_col] == FREE, (r, dx, dy, px_row, px_col)
    # Consecutive poses are neighbouring tile centres, and theta is the way the robot moved.
    for a, b in zip(rows, rows[1:]):
        dx, dy = float(b["x"]) - float(a["x"]), float(b["y"]) - float(a["y"])
        assert max(abs(dx), abs(dy)) == pytest.approx(0.5, abs=1e-6) or (dx, dy) == (0.0, 0.0)
        if (dx, dy) != (0.0, 0.0):
            assert math.remainder(math.atan2(dy, dx) - float(b["theta"]), 2 * math.pi) == pytest.approx(0, abs=1e-5)
    visited = {(int(r["row"]), int(r["col"])) for r in rows}
    assert visited == {tuple(t) for t in np.argwhere(gmap.reachable)}  # the whole floor, cleaned


def test_plan__a_text_map_has_exact_poses_from_the_top_left_corner(tmp_path):
    # 4 rows x 3 columns, start (0, 0) facing north: east twice, then south down the corridor.
    room = tmp_path / "corridor.txt"
    room.write_text("^..\n##.\n##.\n##.\n", encoding="utf-8")
    code, err = run_cli(["task=plan", f"env.map={room}", "plan.planner=zigzag", f"hydra.run.dir={tmp_path / 'run'}"],
                        ROOT)
    assert code == 0, err[-3000:]
    rows = _csv(tmp_path / "run" / "path.csv")
    got = [v for r in rows for v in (float(r["x"]), float(r["y"]), float(r["theta"]), int(r["row"]), int(r["col"]))]
    s = -math.pi / 2
    want = [(0.25, -0.25, math.pi / 2, 0, 0), (0.75, -0.25, 0.0, 0, 1), (1.25, -0.25, 0.0, 0, 2),
            (1.25, -0.75, s, 1, 2), (1.25, -1.25, s, 2, 2), (1.25, -1.75, s, 3, 2)]
    assert got == pytest.approx([v for pose in want for v in pose], abs=1e-6)
    assert (tmp_path / "run" / "path.csv").read_text().splitlines()[:2] == ["step,x,y,theta,row,col",
                                                                           "0,0.25,-0.25,1.570796,0,0"]
    doc = yaml.safe_load((tmp_path / "run" / "path.yaml").read_text())
    assert doc["frame_id"] == "map" and doc["map"] == str(room) and doc["planner"] == "zigzag"
    assert doc["poses"][3] == {"x": 1.25, "y": -0.75, "theta": -1.570796}


def test_plan__a_path_cut_at_the_cap_is_written_with_a_warning(tmp_path):
    room = tmp_path / "corridor.txt"
    room.write_text("^..\n##.\n##.\n##.\n", encoding="utf-8")
    code, err = run_cli(["task=plan", f"env.map={room}", "plan.planner=zigzag", "env.max_steps=2",
                         f"hydra.run.dir={tmp_path / 'run'}"], ROOT)
    assert code == 0, err[-3000:]
    assert "warning: zigzag left" in err and "cut at the cap of 2 steps" in err
    assert len(_csv(tmp_path / "run" / "path.csv")) == 3


@pytest.mark.parametrize("overrides,message", [
    (["plan.planner=astar"], "plan.planner: expected one of ["),
    (["plan.planner=astar"], "got 'astar'"),
    (["env.map=generated"], "env.map: task=plan expected a built-in room or a map file"),
    (["env.map=suite:smoke"], "got 'suite:smoke'"),
    (["eval.speed_mps=-1"], "eval.speed_mps: expected a number of metres a second > 0, got -1"),
], ids=["unknown-planner", "names-it", "generated", "suite", "bad-speed"])
def test_plan__user_errors_are_one_line(tmp_path, overrides, message):
    room = tmp_path / "room.txt"
    room.write_text(">..\n...\n", encoding="utf-8")
    args = ["task=plan", f"env.map={room}", f"hydra.run.dir={tmp_path / 'run'}", *overrides]
    code, err = run_cli(args, ROOT)
    assert_one_line_error(code, err, message)
    assert not (tmp_path / "run" / "path.csv").exists()


def test_cli_checks__accept_task_plan_and_its_key_and_name_it_for_a_typo():
    assert check_group_choices(["task=plan"]) is None
    assert check_overrides(["task=plan", "plan.planner=zigzag", "env.map=living20"]) is None
    problem = check_overrides(["task=plan", "plan.planer=zigzag"])
    assert problem is not None and "plan.planner" in problem
    assert check_overrides(["eval.speed_mps=0.25", "eval.turn_s=0.4"]) is None
