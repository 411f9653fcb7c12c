"""results.json fields exactly as the issue, the table (with Table I on living20), pictures."""

from __future__ import annotations

import json

from PIL import Image

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.evaluation.reports.report import (
    PAPER_TABLE_I,
    dumps,
    format_table,
    results_document,
    write_pictures,
    with_tour_ratio,
    write_results,
)
from components.evaluation.runner import evaluate_planner
from components.planners.greedy import GreedyPlanner
from components.planners.zigzag import ZigzagPlanner

TOP_FIELDS = ["map", "height", "width", "free_tiles", "reachable_tiles", "lower_bound_m", "speed_mps", "turn_s",
              "planners"]
PLANNER_FIELDS = ["planner", "episodes", "cleaned_all", "coverage", "steps", "distance_m", "rotations",
                  "collisions", "revisits", "capped", "cleaning_time_s", "paper_return", "t90_s", "t99_s", "t100_s",
                  "cleaning_time_vs_lane_tour", "path"]


def _doc(name: str = "kitchen12x8", label: str | None = None):
    room = load_room(name)
    make = lambda n: CleaningEnv(room, n, max_steps=5000, seed=0)  # noqa: E731
    results = [evaluate_planner(ZigzagPlanner(), make, 2, name="zigzag"),
               evaluate_planner(GreedyPlanner(), make, 2, name="greedy")]
    return room, results_document(room, results, label)


def test_results_document__fields_exactly_as_the_issue():
    room, doc = _doc()
    assert list(doc) == TOP_FIELDS
    assert doc["map"] == "kitchen12x8" and (doc["height"], doc["width"]) == (12, 8)
    assert doc["free_tiles"] == room.free_tiles and doc["reachable_tiles"] == room.reachable_tiles
    assert doc["lower_bound_m"] == (room.reachable_tiles - 1) * 0.5
    for entry in doc["planners"]:
        assert list(entry) == PLANNER_FIELDS
        assert entry["episodes"] == 2 and entry["cleaned_all"] == 1.0 and entry["capped"] == 0
        path = entry["path"]
        assert path[0] == [*room.start, room.heading] and len(path) == entry["steps"] + 1
        assert all(isinstance(v, int) for state in path for v in state)
    assert [p["planner"] for p in doc["planners"]] == ["zigzag", "greedy"]


def test_results_json__round_trips_with_compact_paths(tmp_path):
    _, doc = _doc(label="some/file.txt")
    out = write_results(doc, tmp_path / "run")
    assert out.name == "results.json"
    assert json.loads(out.read_text()) == json.loads(json.dumps(doc))
    text = dumps(doc)
    assert text.count("\n") < 60  # each path on one line
    assert json.loads(text)["map"] == "some/file.txt"


def test_table__paper_columns_only_on_living20():
    _, doc = _doc()
    table = format_table(doc)
    assert "zigzag" in table and "greedy" in table and "paper" not in table
    assert "lower bound 33.0 m" in table
    _, living = _doc("living20")
    table = format_table(living)
    zig = next(line for line in table.splitlines() if line.startswith("zigzag"))
    assert "201.0" in zig and "172" in zig
    assert "paper m" in table and PAPER_TABLE_I["random"] == ("Random", 33830.1, 24847)
    assert PAPER_TABLE_I["policy"][1:] == (194.0, 162)


def test_table__lane_tour_column_only_when_a_row_has_the_ratio():
    _, doc = _doc()
    header = format_table(doc).splitlines()[1]
    assert "T99 s" in header and "vs lane_tour" not in header
    assert "lane tour" not in format_table(doc)
    doc["planners"] = with_tour_ratio(doc["planners"], reference="zigzag")
    table = format_table(doc).splitlines()
    assert table[1].rstrip().endswith("vs lane_tour")
    zig = next(line for line in table if line.startswith("zigzag"))
    assert zig.rstrip().endswith("1.000x")


def test_pictures__one_png_per_planner(tmp_path):
    room, doc = _doc()
    files = write_pictures(room, doc, tmp_path)
    assert sorted(f.name for f in files) == ["path_greedy.png", "path_zigzag.png"]
    for f in files:
        with Image.open(f) as img:
            assert img.size[0] > 100 and img.size[1] > 100
