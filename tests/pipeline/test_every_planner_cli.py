"""Every planner of the registry through the real command line, on a small map of each format.

``task=evaluate`` plays all of them in one run and ``task=plan`` each on its own, on a text
map, a MovingAI ``.map`` and a ROS ``.yaml`` + ``.pgm`` of the same room: exit status 0, a
well-formed ``results.json`` or ``path.csv`` + ``path.yaml``, every move between neighbouring
free tiles, and each planner that describes its plan (``lane_tour`` among them) says so
under the table. ``policy`` and ``policy_sample`` play the shipped cleaner's file.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli_inprocess import run_cli
from components.env.maps.loader import load_map
from components.policies import shipped_policy_path

REGISTRY_FILE = Path(__file__).resolve().parents[2] / "pipeline" / "conf" / "planners" / "registry.yaml"
PLANNERS = list(yaml.safe_load(REGISTRY_FILE.read_text()))
#: Learned policies trained with a range sensor: they read the known map, so they run with one.
SENSOR_ONLY = {"cleaner_online"}
FULL_MAP = [p for p in PLANNERS if p not in SENSOR_ONLY]
#: The room: 5 x 7 tiles, two obstacles, free tile (0, 0) the start.
ROWS = [".......", ".#.....", ".......", "....#..", "......."]
#: Planners whose plan describes itself in a line under the results table.
NOTES = {"tour": "tour: LKH tour", "boustrophedon": "boustrophedon: ", "lane_tour": "lane_tour: lane tour from"}
#: Fewer local-search rounds for lane_tour: seconds, not a minute, on a busy machine.
FAST = ["planners.lane_tour.kicks=5"]


def _write_maps(folder: Path) -> dict[str, Path]:
    text = folder / "room.txt"
    text.write_text("\n".join(ROWS) + "\n", encoding="utf-8")
    movingai = folder / "room.map"
    movingai.write_text(f"type octile\nheight {len(ROWS)}\nwidth {len(ROWS[0])}\nmap\n"
                        + "\n".join(r.replace("#", "@") for r in ROWS) + "\n", encoding="utf-8")
    pixels = np.array([[0 if ch == "#" else 254 for ch in row] for row in ROWS], dtype=np.uint8)
    (folder / "room.pgm").write_bytes(b"P5\n%d %d\n255\n" % (pixels.shape[1], pixels.shape[0]) + pixels.tobytes())
    ros = folder / "room.yaml"  # 0.5 m a pixel: one pixel a tile
    ros.write_text("image: room.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                   "free_thresh: 0.196\n", encoding="utf-8")
    return {"text": text, "movingai": movingai, "ros": ros}


@pytest.fixture(scope="module")
def maps(tmp_path_factory) -> dict[str, Path]:
    return _write_maps(tmp_path_factory.mktemp("maps"))


@pytest.fixture(autouse=True)
def _own_tour_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CLEANING_ROBOTS_CACHE", str(tmp_path / "cache"))


def _assert_walk(cells: list[tuple[int, int]], free: np.ndarray) -> None:
    """Every cell on the free floor and every move to a neighbouring tile (or staying put)."""
    assert cells and cells[0] == (0, 0)
    for (r0, c0), (r1, c1) in zip(cells, cells[1:]):
        assert max(abs(r1 - r0), abs(c1 - c0)) <= 1, (r0, c0, r1, c1)
    assert all(free[r, c] for r, c in cells)


def test_registry__holds_the_planners_the_readme_lists():
    assert {"random", "zigzag", "greedy", "tour", "boustrophedon", "policy", "policy_sample", "cleaner",
            "lane_tour"} <= set(PLANNERS)


def test_maps__the_three_formats_hold_the_same_room(maps):
    grids = {fmt: load_map(str(path)).obstacles for fmt, path in maps.items()}
    assert all(np.array_equal(g, grids["text"]) for g in grids.values()) and grids["text"].shape == (5, 7)


@pytest.mark.parametrize("fmt", ["text", "movingai", "ros"])
def test_cli__evaluate_plays_every_registered_planner(tmp_path, maps, fmt, capsys):
    args = ["task=evaluate", f"env.map={maps[fmt]}", f"eval.planners=[{','.join(FULL_MAP)}]",
            f"eval.checkpoint={shipped_policy_path('cleaner')}", "eval.pictures=false", *FAST,
            f"hydra.run.dir={tmp_path / 'run'}", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"]
    code, err = run_cli(args, tmp_path)
    assert code == 0 and "Traceback" not in err, err[-3000:]
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert (doc["height"], doc["width"], doc["free_tiles"], doc["reachable_tiles"]) == (5, 7, 33, 33)
    assert [p["planner"] for p in doc["planners"]] == FULL_MAP
    code, err = run_cli([*args[:2], f"eval.planners=[{','.join(SENSOR_ONLY)}]", "env.sensor.radius=4", *args[3:-2],
                         f"hydra.run.dir={tmp_path / 'sensor'}", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"],
                        tmp_path)
    assert code == 0 and "Traceback" not in err, err[-3000:]
    rows = [*doc["planners"], *json.loads((tmp_path / "sensor" / "results.json").read_text())["planners"]]
    assert [p["planner"] for p in rows] == [*FULL_MAP, *SENSOR_ONLY]
    free = ~load_map(str(maps[fmt])).obstacles
    for row in rows:
        assert row["episodes"] == 1 and 0 < row["coverage"] <= 1 and row["steps"] == len(row["path"]) - 1
        assert all(len(step) == 3 and 0 <= step[2] < 8 for step in row["path"])
        _assert_walk([(r, c) for r, c, _ in row["path"]], free)
        if row["planner"] != "random":  # the others clean this small room
            assert row["cleaned_all"] == 1.0 and row["collisions"] == 0, row["planner"]
    out = capsys.readouterr().out
    for planner, words in NOTES.items():
        assert sum(line.startswith(words) for line in out.splitlines()) == 1, (planner, out[-3000:])


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("fmt", ["text", "movingai", "ros"])
def test_cli__plan_writes_the_path_of_every_registered_planner(tmp_path, maps, fmt, planner):
    args = ["task=plan", f"env.map={maps[fmt]}", f"plan.planner={planner}",
            f"eval.checkpoint={shipped_policy_path('cleaner')}", *FAST, f"hydra.run.dir={tmp_path / 'run'}",
            *(["env.sensor.radius=4"] if planner in SENSOR_ONLY else [])]
    code, err = run_cli(args, tmp_path)
    assert code == 0 and "Traceback" not in err, err[-3000:]
    with (tmp_path / "run" / "path.csv").open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    seen = ["seen"] if planner in SENSOR_ONLY else []  # with a sensor: the tiles known after each step
    assert rows and list(rows[0]) == ["step", "x", "y", "theta", "row", "col", *seen]
    assert [int(r["step"]) for r in rows] == list(range(len(rows)))
    doc = yaml.safe_load((tmp_path / "run" / "path.yaml").read_text())
    assert doc["frame_id"] == "map" and doc["planner"] == planner and doc["map"] == str(maps[fmt])
    assert doc["poses"] == [{"x": float(r["x"]), "y": float(r["y"]), "theta": float(r["theta"])} for r in rows]
    cells = [(int(r["row"]), int(r["col"])) for r in rows]
    _assert_walk(cells, ~load_map(str(maps[fmt])).obstacles)
    for r in rows:  # the tile centre in metres: x east, y north in the grid frame and in this ROS map's
        row, col = int(r["row"]), int(r["col"])
        y = -(row + 0.5) * 0.5 if fmt != "ros" else (len(ROWS) - row - 0.5) * 0.5
        assert (float(r["x"]), float(r["y"])) == pytest.approx(((col + 0.5) * 0.5, y))
    if planner != "random":
        assert set(cells) == {(r, c) for r in range(5) for c in range(7) if ROWS[r][c] == "."}


def test_cli__a_policy_trained_with_a_sensor_on_the_full_map_is_one_line(tmp_path, maps):
    code, err = run_cli(["task=plan", f"env.map={maps['text']}", "plan.planner=cleaner_online",
                         f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    lines = err.strip().splitlines()
    assert code == 2 and "Traceback" not in err and len(lines) == 1, err[-3000:]
    assert lines[0].startswith("error: plan.planner: 'cleaner_online' cannot read this env's observation") and \
        "env.sensor.radius=full" in lines[0]
