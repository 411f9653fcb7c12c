"""Issue 18, point 1: what a robot pays (cleaning time) and the paper's return, on a map worked by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from components.evaluation.reports.aggregate import AGGREGATE_FIELDS, aggregate, room_ratios
from components.evaluation.metrics import DEFAULT_SPEED_MPS, DEFAULT_TURN_S, CleaningTime
from components.evaluation.reports.report import format_table, results_document
from components.evaluation.runner import evaluate_planner
from components.evaluation.reports.suite_report import format_suite_table
from components.evaluation.reports.table_i import COLUMNS, table_markdown, table_rows
from components.tracking.schema import planner_metrics

ROOT = Path(__file__).resolve().parents[2]

# The room, start (0, 0) facing east (rows: '#' obstacle):
#     . . .
#     # . .
# The script, step by step (turns in 45-degree units; see docs/rules.md):
#   S  : 2 turns, into the obstacle (1, 0): a collision, 0 m, reward -2 - 1
#   E  : 2 turns, onto (0, 1):  0.5 m,  reward -1
#   SE : 1 turn,  onto (1, 2):  0.707 m, reward -0.5
#   N  : 3 turns, onto (0, 2):  0.5 m,  reward -1.5
#   W  : 2 turns, back on the clean (0, 1): a revisit, 0.5 m, reward -1 - 1
#   S  : 2 turns, onto (1, 1), the last dirty tile: 0.5 m, reward -1
SCRIPT = (6, 0, 7, 2, 4, 6)
DISTANCE_M = 4 * 0.5 + 0.5 * math.sqrt(2)
ROTATIONS = 2 + 2 + 1 + 3 + 2 + 2
PAPER_RETURN = (-2 - 1) + (-1) + (-0.5) + (-1.5) + (-1 - 1) + (-1)


class Script:
    """Plays a fixed list of actions (one batch row)."""

    deterministic = True

    def __init__(self, actions: tuple[int, ...]) -> None:
        self.actions, self.i = actions, 0

    def reset(self) -> None:
        self.i = 0

    def __call__(self, td):
        td.set("action", torch.tensor([self.actions[self.i]]))
        self.i += 1
        return td


def _room() -> GridMap:
    return GridMap(np.array([[False, False, False], [True, False, False]]), (0, 0), 0, "hand")


def _result(name: str = "script", actions: tuple[int, ...] = SCRIPT):
    room = _room()
    return room, evaluate_planner(Script(actions), lambda n: CleaningEnv(room, n, max_steps=50), 1, name=name)


def test_cleaning_time__distance_over_speed_plus_turns_times_turn_time_on_a_hand_worked_map():
    room, result = _result()
    (episode,) = result.episodes
    assert episode.steps == 6 and episode.cleaned_all and episode.collisions == 1 and episode.revisits == 1
    assert episode.distance_m == pytest.approx(DISTANCE_M) and episode.rotations == ROTATIONS == 12
    assert episode.paper_return == pytest.approx(PAPER_RETURN) and PAPER_RETURN == -9.0
    entry = results_document(room, [result])["planners"][0]
    assert entry["cleaning_time_s"] == pytest.approx(DISTANCE_M / 0.3 + 12 * 0.5)  # 15.02 s at the defaults
    assert entry["paper_return"] == pytest.approx(-9.0)
    doc = results_document(room, [result], time_model=CleaningTime(speed_mps=0.5, turn_s=1.0))
    assert (doc["speed_mps"], doc["turn_s"]) == (0.5, 1.0)
    assert doc["planners"][0]["cleaning_time_s"] == pytest.approx(DISTANCE_M / 0.5 + 12 * 1.0)  # 17.41 s
    assert CleaningTime(0.3, 0.0).seconds(DISTANCE_M, ROTATIONS) == pytest.approx(DISTANCE_M / 0.3)


def test_paper_return__is_the_env_reward_summed_whatever_env_rewards_say():
    room = _room()
    env = lambda n: CleaningEnv(room, n, max_steps=50, reward_clean=-3.0, reward_obstacle=-5.0,  # noqa: E731
                                reward_per_turn=-0.25)
    (episode,) = evaluate_planner(Script(SCRIPT), env, 1).episodes
    assert episode.paper_return == pytest.approx(-5.0 - 3.0 - 0.25 * ROTATIONS)


def test_every_report_shows_the_cleaning_time_and_the_return():
    room, result = _result()
    doc = results_document(room, [result], label="hand")
    table = format_table(doc)
    head, _, row = table.splitlines()[1:4]
    assert "time s" in head and "return" in head
    assert f"{DISTANCE_M / 0.3 + 6:.1f}" in row and "-9.0" in row
    assert "0.3 m/s" in table and "0.5 s per 45 degrees" in table
    (table_row,) = table_rows(doc)
    assert list(table_row) == list(COLUMNS) and COLUMNS[:8] == (
        "planner", "paper_label", "coverage", "cleaned_all", "distance_m", "rotations", "paper_distance_m",
        "paper_rotations")  # the older columns keep their places
    assert table_row["cleaning_time_s"] == round(DISTANCE_M / 0.3 + 6, 1) and table_row["paper_return"] == -9.0
    assert "| time s | return |" in table_markdown(doc)  # the Markdown reads: headings for reading, not field names
    metrics = planner_metrics(doc, "script")
    assert metrics["eval/cleaning_time_s"] == pytest.approx(DISTANCE_M / 0.3 + 6) and metrics["eval/paper_return"] == -9.0


def test_suite_aggregates__cleaning_time_against_zigzag():
    room, mine = _result("mine")
    # "zigzag" here: the same room cleaned by a longer script (one more revisit: E then W at the end).
    _, slow = _result("zigzag", (6, 0, 7, 2, 4, 0, 4, 6))
    doc = results_document(room, [mine, slow])
    ratios = room_ratios(doc)
    zig = doc["planners"][1]
    assert ratios["mine"]["cleaning_time_vs_zigzag"] == pytest.approx(
        doc["planners"][0]["cleaning_time_s"] / zig["cleaning_time_s"]) and ratios["zigzag"]["cleaning_time_vs_zigzag"] == 1
    assert zig["cleaning_time_s"] == pytest.approx((DISTANCE_M + 1.0) / 0.3 + (12 + 4 + 4) * 0.5)
    mine_agg = aggregate([doc])[0]
    at = AGGREGATE_FIELDS.index("cleaning_time_vs_zigzag_median")  # right after the older ratios
    assert list(mine_agg) == list(AGGREGATE_FIELDS) and AGGREGATE_FIELDS[at - 2:at + 2] == (
        "distance_vs_best_classical_median", "distance_vs_best_classical_p90", "cleaning_time_vs_zigzag_median",
        "cleaning_time_vs_zigzag_p90")
    suite = {"suite": "hand", "episodes": 1, "speed_mps": 0.3, "turn_s": 0.5, "rooms": [doc],
             "aggregates": aggregate([doc])}
    assert "time/zigzag" in format_suite_table(suite) and "0.3 m/s" in format_suite_table(suite)
    old = {**doc, "planners": [{k: v for k, v in p.items() if k != "cleaning_time_s"} for p in doc["planners"]]}
    assert room_ratios(old)["mine"]["cleaning_time_vs_zigzag"] is None  # results written before the field


@pytest.mark.parametrize("speed,turn,message", [
    (0, 0.5, "speed_mps: expected a number of metres a second > 0, got 0"),
    (-0.3, 0.5, "speed_mps: expected a number of metres a second > 0, got -0.3"),
    (float("nan"), 0.5, "speed_mps: expected"),
    (True, 0.5, "speed_mps: expected"),
    ("fast", 0.5, "speed_mps: expected"),
    (0.3, -1, "turn_s: expected a number of seconds per 45-degree turn >= 0, got -1"),
])
def test_cleaning_time__a_bad_speed_or_turn_time_is_a_clear_error(speed, turn, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        CleaningTime(speed_mps=speed, turn_s=turn)


def test_defaults__the_config_keys_and_the_components_agree():
    cfg = OmegaConf.load(ROOT / "pipeline" / "conf" / "config.yaml")
    assert (cfg.eval.speed_mps, cfg.eval.turn_s) == (DEFAULT_SPEED_MPS, DEFAULT_TURN_S) == (0.3, 0.5)
