"""A long evaluation reports its steps and coverage: a line every LOG_EVERY_S in logs."""

from __future__ import annotations

import logging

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


def test_eval_progress__a_short_evaluation_stays_quiet(caplog):
    caplog.set_level(logging.INFO, logger=progress.__name__)
    run_episodes(ZigzagPlanner(), CleaningEnv(load_room("empty5x5"), 1, max_steps=100))
    assert not [r for r in caplog.records if r.name == progress.__name__]
