"""A long evaluation reports its steps and coverage: a line every LOG_EVERY_S in logs."""

from __future__ import annotations

import logging
import re

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.evaluation import progress
from components.evaluation.runner import run_episodes
from components.planners.zigzag import ZigzagPlanner


def test_eval_progress__a_long_evaluation_logs_steps_and_coverage(monkeypatch, caplog):
    monkeypatch.setattr(progress, "QUIET_S", 0.0)  # as if it had run for long already
    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.0)
    caplog.set_level(logging.INFO, logger=progress.__name__)
    [metrics], _ = run_episodes(ZigzagPlanner(), CleaningEnv(load_room("living20"), 1, max_steps=2000))
    lines = [r.getMessage() for r in caplog.records if r.name == progress.__name__]
    assert len(lines) == metrics.steps  # one a step at these settings
    assert lines[0].startswith("evaluating ZigzagPlanner: step 1, 1/1 rows playing, coverage ")
    assert "coverage 100.0%" in lines[-1] or metrics.coverage < 1.0


def test_eval_progress__coverage_grows_while_the_rows_play(monkeypatch, caplog):
    # It read 100.0% from the first line on: the tally's dirty_left stayed 0 until a row ended.
    monkeypatch.setattr(progress, "QUIET_S", 0.0)
    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.0)
    caplog.set_level(logging.INFO, logger=progress.__name__)
    env = CleaningEnv([load_room("living20"), load_room("empty5x5")], 2, max_steps=2000)
    episodes, _ = run_episodes(ZigzagPlanner(), env)
    lines = [r.getMessage() for r in caplog.records if r.name == progress.__name__]
    shown = [float(re.search(r"coverage ([0-9.]+)%", line).group(1)) for line in lines]
    assert shown[0] < 10.0
    assert shown == sorted(shown)
    assert shown[-1] == round(100 * sum(m.coverage for m in episodes) / 2, 1)
    assert any("1/2 rows playing" in line for line in lines)  # empty5x5 ends first; living20 plays on


def test_eval_progress__a_short_evaluation_stays_quiet(caplog):
    caplog.set_level(logging.INFO, logger=progress.__name__)
    run_episodes(ZigzagPlanner(), CleaningEnv(load_room("empty5x5"), 1, max_steps=100))
    assert not [r for r in caplog.records if r.name == progress.__name__]
