"""``LiveEpisode``: one step at a time, counting exactly as the evaluation runner does."""

from __future__ import annotations

import numpy as np
import pytest

from components.env.constants import CLEAN, DIRTY
from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.evaluation.live import LiveEpisode
from components.evaluation.runner import run_episodes
from components.planners.greedy import GreedyPlanner
from components.planners.zigzag import ZigzagPlanner
from conftest import draw


def _play_out(live: LiveEpisode) -> list[tuple[int, int, int]]:
    frame, path = live.frame, [(*live.frame.position, live.frame.heading)]
    while not frame.done:
        frame = live.step()
        path.append((*frame.position, frame.heading))
    return path


@pytest.mark.parametrize("planner", [ZigzagPlanner, GreedyPlanner], ids=["zigzag", "greedy"])
def test_live__counters_and_path_match_the_runner(planner):
    room = load_room("kitchen12x8")
    [metrics], path = run_episodes(planner(), CleaningEnv(room, 1, max_steps=400))
    live = LiveEpisode(planner(), CleaningEnv(room, 1, max_steps=400))
    assert _play_out(live) == path
    f = live.frame
    assert (f.step, f.rotations, f.collisions, f.terminated) == (metrics.steps, metrics.rotations,
                                                                 metrics.collisions, metrics.cleaned_all)
    assert f.distance_m == pytest.approx(metrics.distance_m) and f.coverage == pytest.approx(metrics.coverage)


def test_live__grid_shows_visited_tiles_clean_and_the_cap_truncates():
    gmap = draw("....#", "..#..", "#####", "#....", start=(0, 0))  # row 3 cannot be reached
    live = LiveEpisode(ZigzagPlanner(), CleaningEnv(gmap, 1, max_steps=3))
    first = live.frame
    assert first.step == 0 and first.clean_tiles == 1 and first.reachable_tiles == 8
    assert first.grid[0, 0] == CLEAN and (first.grid[0, 1:4] == DIRTY).all()
    path = _play_out(live)
    end = live.frame
    assert end.truncated and not end.terminated and end.step == 3 and len(path) == 4
    visited = {(r, c) for r, c, _ in path}
    assert {tuple(t) for t in np.argwhere(end.grid == CLEAN)} == visited
    assert end.clean_tiles == len(visited) and end.coverage == pytest.approx(len(visited) / 8)
    assert live.step() is end  # no step past the end


def test_live__reset_starts_a_new_episode_with_zero_counters():
    live = LiveEpisode(ZigzagPlanner(), CleaningEnv(load_room("empty5x5"), 1, max_steps=100))
    for _ in range(6):
        live.step()
    assert live.frame.distance_m > 0 and live.frame.rotations > 0
    again = live.reset()
    assert (again.episode, again.step, again.distance_m, again.rotations, again.clean_tiles) == (2, 0, 0.0, 0, 1)
    assert again.position == load_room("empty5x5").start


def test_live__refuses_a_batched_env():
    with pytest.raises(ValueError, match="expected a one-row CleaningEnv"):
        LiveEpisode(ZigzagPlanner(), CleaningEnv(load_room("empty5x5"), 4))
