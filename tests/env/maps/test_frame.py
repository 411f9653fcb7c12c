"""A map's frame (issue 18, point 4): tile centres in metres, headings in radians."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from components.env.maps.frame import MapFrame, grid_frame
from components.env.maps.rosmap import read_rosmap, ros_frame
from components.evaluation.poses import number, path_poses, write_path_csv, write_path_yaml


def test_grid_frame__top_left_corner_x_east_y_north():
    frame = grid_frame()
    assert frame.tile_centre(0, 0) == (0.25, -0.25)
    assert frame.tile_centre(3, 7) == (3.75, -1.75)  # col 7: x = 7.5 x 0.5; row 3: y = -3.5 x 0.5
    assert [frame.theta(h) for h in range(8)] == pytest.approx(
        [0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi, -3 * math.pi / 4, -math.pi / 2, -math.pi / 4])


def test_ros_frame__origin_is_the_bottom_left_corner_and_y_grows_up_the_image(tmp_path: Path):
    pixels = np.full((23, 31), 254, dtype=np.uint8)  # 0.1 m a pixel: 2.3 m x 3.1 m, 5 x 7 tiles
    (tmp_path / "m.pgm").write_bytes(b"P5\n31 23\n255\n" + pixels.tobytes())
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\norigin: [-1.0, 2.0, 0.0]\n")
    frame = ros_frame(tmp_path / "m.yaml")
    assert read_rosmap(tmp_path / "m.yaml").shape == (5, 7)
    assert frame.top_m == pytest.approx(2.3) and (frame.origin_x, frame.origin_y, frame.yaw) == (-1.0, 2.0, 0.0)
    assert frame.tile_centre(0, 0) == pytest.approx((-0.75, 2.0 + 2.3 - 0.25))
    assert frame.tile_centre(3, 2) == pytest.approx((-1.0 + 1.25, 2.0 + 2.3 - 1.75))


def test_frame__a_yaw_turns_the_map_about_its_origin():
    frame = MapFrame(origin_x=1.0, origin_y=2.0, yaw=math.pi / 2, top_m=1.0)
    # Unturned, tile (0, 0)'s centre is 0.25 m right of the origin and 0.75 m up; turned a quarter left:
    assert frame.tile_centre(0, 0) == pytest.approx((1.0 - 0.75, 2.0 + 0.25))
    assert frame.theta(0) == pytest.approx(math.pi / 2) and frame.theta(2) == pytest.approx(math.pi)
    assert frame.theta(6) == pytest.approx(0.0)


def test_frame__bad_values_are_clear_errors():
    with pytest.raises(ValueError, match="origin_x: expected a finite number, got nan"):
        MapFrame(origin_x=float("nan"))
    with pytest.raises(ValueError, match="tile_size_m: expected a number > 0, got 0.0"):
        MapFrame(tile_size_m=0)
    with pytest.raises(ValueError, match="heading: expected an integer in 0..7, got 8"):
        grid_frame().theta(8)
    with pytest.raises(ValueError, match=r"path\[1\]: expected \[row, col, heading\]"):
        path_poses([(0, 0, 0), (0, 1)], grid_frame())


def test_pose_files__numbers_stay_numbers_in_yaml(tmp_path: Path):
    assert number(1e-6) == "0.000001" and number(-0.0) == "0.0" and number(2.0) == "2.0"
    frame = MapFrame(origin_x=-0.25 + 1e-6, origin_y=0.0)
    poses = path_poses([(0, 0, 0), (0, 1, 4)], frame)
    write_path_csv(poses, tmp_path)
    doc = yaml.safe_load(write_path_yaml(poses, tmp_path, frame, {"map": "x.txt"}).read_text())
    assert doc == {"frame_id": "map", "map": "x.txt", "tile_size_m": 0.5,
                   "poses": [{"x": 1e-6, "y": -0.25, "theta": 0.0}, {"x": 0.500001, "y": -0.25, "theta": 3.141593}]}
    assert (tmp_path / "path.csv").read_text().splitlines() == [
        "step,x,y,theta,row,col", "0,0.000001,-0.25,0.0,0,0", "1,0.500001,-0.25,3.141593,0,1"]
