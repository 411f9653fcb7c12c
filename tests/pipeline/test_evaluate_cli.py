"""``python -m pipeline.run task=evaluate``: results.json and pictures; user errors in one line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from cli_inprocess import run_cli
from components.env.maps.rooms import load_room
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner
from components.planners.greedy import GreedyPlanner
from components.planners.tours.tour import TourPlanner
from pipeline.settings.errors import ConfigError
from pipeline.build import build_planners
from pipeline.evaluate import evaluate_map
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import load_settings

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "pipeline" / "conf"
PLANNER_FIELDS = ["planner", "episodes", "cleaned_all", "coverage", "steps", "distance_m", "rotations",
                  "collisions", "revisits", "capped", "cleaning_time_s", "paper_return", "t90_s", "t99_s", "t100_s",
                  "cleaning_time_vs_lane_tour", "path"]


def _cli(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, CLEANING_ROBOTS_CACHE=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, "-m", "pipeline.run", "task=evaluate", f"hydra.run.dir={tmp_path / 'run'}",
                           f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", *overrides], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def _cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose(config_name="config", overrides=["task=evaluate", *overrides])


def _settings(*overrides: str):
    return load_settings(_cfg(*overrides))


def planner_names(settings) -> list[str]:
    return list(settings.eval.planners)


def eval_max_steps(settings, room) -> int:
    return episode_cap(settings.eval, settings.env, room)


def test_cli__writes_results_json_pictures_and_a_table(tmp_path):
    proc = _cli(tmp_path, "env.map=kitchen12x8", "eval.planners=[random,zigzag,greedy,tour,boustrophedon]",
                "eval.episodes=2", "seed=3")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["map"] == "kitchen12x8" and doc["reachable_tiles"] == load_room("kitchen12x8").reachable_tiles
    assert [p["planner"] for p in doc["planners"]] == ["random", "zigzag", "greedy", "tour", "boustrophedon"]
    for p in doc["planners"]:
        assert list(p) == PLANNER_FIELDS and p["episodes"] == 2
        assert (tmp_path / "run" / f"path_{p['planner']}.png").is_file()
    tour = doc["planners"][3]
    assert tour["cleaned_all"] == 1.0 and tour["distance_m"] >= doc["lower_bound_m"]
    assert "zigzag" in proc.stdout and "lower bound" in proc.stdout
    assert "boustrophedon: 7 cells from a sweep along rows" in proc.stdout
    assert doc["planners"][4]["cleaned_all"] == 1.0 and doc["planners"][4]["collisions"] == 0
    assert list((tmp_path / "cache" / "tours").glob("*.json"))
    # "cut at the cap" only under a table where an episode was cut.
    assert ("cut at the cap" in proc.stdout) == any(p["capped"] for p in doc["planners"])
    # The room's run reads on its page: its table (each planner once, collisions and cleaning time, rounded);
    # its duration is the evaluation's, not the logging's.
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    (room,) = client.search_runs([client.get_experiment_by_name("cleaning-robot-evaluate").experiment_id],
                                 "tags.kind = 'room'")
    note = room.data.tags["mlflow.note.content"]
    assert "| planner | paper's row | cleaned | coverage | distance m | rotations | collisions | time s |" in note
    assert [line.split(" | ")[0] for line in note.splitlines() if line.startswith("| ") and "%" in line] == [
        "| random", "| zigzag", "| greedy", "| tour", "| boustrophedon"]
    assert f"| {doc['planners'][1]['distance_m']:,.1f} |" in note
    played = sum(float(s) for s in re.findall(r": 2 episodes in ([0-9.]+) s", proc.stdout + proc.stderr))
    assert played > 0 and (room.info.end_time - room.info.start_time) / 1000 >= played


@pytest.mark.parametrize("overrides,message", [
    (["env.map=kitchen12x8", "eval.planners=[zigzag,astar]"], "unknown planner 'astar'"),
    (["env.map=BAD", "eval.planners=[zigzag]"], "unknown tile character 'x'"),
    (["env.map=kitchen12x8", "eval.planners=[zigzag]", "eval.speed_mps=0"],
     "eval.speed_mps: expected a number of metres a second > 0, got 0"),
    (["env.map=suite:smoke", "eval.planners=[zigzag]", "eval.turn_s=-1"],
     "eval.turn_s: expected a number of seconds per 45-degree turn >= 0, got -1"),
], ids=["bad-planner", "unreadable-map", "bad-speed", "bad-turn-time-suite"])
def test_cli__user_errors_are_one_line_and_exit_non_zero(tmp_path, monkeypatch, overrides, message):
    bad = tmp_path / "bad.txt"
    bad.write_text("....\n..x.\n")
    overrides = [o.replace("BAD", str(bad)) for o in overrides]
    monkeypatch.setenv("CLEANING_ROBOTS_CACHE", str(tmp_path / "cache"))
    # In this process (the real argv handling and error report): a refusal needs no interpreter of its own.
    code, err = run_cli(["task=evaluate", f"hydra.run.dir={tmp_path / 'run'}",
                         f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", *overrides], tmp_path)
    assert code == 2
    assert "Traceback" not in err
    assert err.strip().startswith("error:") and message in err
    assert len(err.strip().splitlines()) == 1, err[-2000:]
    assert not (tmp_path / "run" / "results.json").exists()


@pytest.mark.parametrize("overrides,message", [
    (["env.map=no/such/room.txt"], "unknown map 'no/such/room.txt'"),
    (["env.map=kitchen12x8", "eval.planners=[policy]"], "eval.checkpoint: expected a checkpoint file"),
    (["env.map=kitchen12x8", "eval.planners=[policy]", "eval.checkpoint=no/such.pt"], "no such file"),
    (["env.map=kitchen12x8", "eval.episodes=0"], "eval.episodes: expected a positive integer"),
], ids=["missing-map", "policy-without-checkpoint", "missing-checkpoint", "bad-episodes"])
def test_evaluate_task__other_user_errors_are_the_kinds_run_reports_in_one_line(overrides, message):
    from pipeline.run import USER_ERRORS, run_task

    with pytest.raises(USER_ERRORS, match=message):
        run_task(_cfg(*overrides))


def test_planner_names__checked_against_the_registry():
    assert planner_names(_settings()) == ["random", "zigzag", "greedy", "tour", "boustrophedon", "cleaner"]
    assert planner_names(_settings("eval.planners=greedy")) == ["greedy"]
    with pytest.raises(ConfigError, match=r"expected names from \['bastar', 'boustrophedon', 'cleaner', 'cleaner_online', "
                                         r"'frontier', 'greedy', 'known_greedy', 'lane_replan', 'lane_tour', 'policy', "
                                         r"'policy_sample', 'random', 'tour', 'zigzag'\]"):
        planner_names(_settings("eval.planners=[greedy,nope]"))
    with pytest.raises(ConfigError, match="expected each planner once"):
        planner_names(_settings("eval.planners=[greedy,greedy]"))
    with pytest.raises(ConfigError, match="expected a list of planner names"):
        planner_names(_settings("eval.planners=[]"))


def test_build_planners__from_the_registry_with_the_run_settings(tmp_path):
    cfg = _settings("env.block_corner_cutting=true", "seed=9", f"planners.tour.cache_dir={tmp_path}")
    planners = build_planners(cfg, ["random", "greedy", "tour"])
    assert planners["random"].seed == 9 and planners["greedy"].block_corner_cutting
    assert isinstance(planners["tour"], TourPlanner) and planners["tour"].cache.directory == tmp_path
    with pytest.raises(ConfigError, match="planner 'tour': LKH max_trials"):
        build_planners(_settings("planners.tour.max_trials=0"), ["tour"])
    bcd = build_planners(cfg, ["boustrophedon"])["boustrophedon"]
    assert isinstance(bcd, BoustrophedonPlanner) and bcd.block_corner_cutting and bcd.axes == (1, 0)
    with pytest.raises(ConfigError, match=r"planner 'boustrophedon': axes: expected a non-empty list"):
        build_planners(_settings("planners.boustrophedon.axes=[diagonal]"), ["boustrophedon"])
    with pytest.raises(FileNotFoundError, match="no such file"):
        build_planners(_settings(f"eval.checkpoint={tmp_path / 'missing.pt'}"), ["policy"])


def test_eval_max_steps__auto_grows_with_the_room_unless_set():
    room = load_room("living20")
    assert eval_max_steps(_settings(), room) == 50 * room.reachable_tiles
    assert eval_max_steps(_settings("eval.max_steps_per_tile=1"), room) == 500  # at least env.max_steps
    assert eval_max_steps(_settings("eval.max_steps=123"), room) == 123
    with pytest.raises(ConfigError, match="eval.max_steps: expected a positive integer"):
        eval_max_steps(_settings("eval.max_steps=0"), room)


def test_evaluate_map__importable_without_hydra(tmp_path):
    room = load_room("corridor4x30")
    lines = []
    doc = evaluate_map(room, {"greedy": GreedyPlanner()}, env=_settings().env, episodes=1, max_steps=1000,
                       out_dir=tmp_path, pictures=False, echo=lines.append)
    assert doc["planners"][0]["cleaned_all"] == 1.0
    assert (tmp_path / "results.json").is_file() and not list(tmp_path.glob("*.png"))
    assert "greedy" in lines[0] and "cut at the cap" not in lines[0]  # nothing was cut
    evaluate_map(room, {"greedy": GreedyPlanner()}, env=_settings().env, episodes=1, max_steps=5, echo=lines.append)
    assert lines[1].endswith("1 episode(s) cut at the cap of 5 steps")
