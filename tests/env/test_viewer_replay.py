"""The notebook replay: counters rebuilt from a path agree with the runner, the slider redraws."""

from __future__ import annotations

import pytest

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.env.viewer_replay import EpisodeFrames
from components.env.viewer_replay import episode_replay, path_counters
from components.evaluation.runner import run_episodes
from components.planners.greedy import GreedyPlanner
from components.planners.random import RandomPlanner
from conftest import draw


@pytest.mark.parametrize("planner", [lambda: RandomPlanner(seed=3), GreedyPlanner], ids=["random", "greedy"])
def test_path_counters__end_where_the_runner_does(planner):
    room = load_room("kitchen12x8")
    [m], path = run_episodes(planner(), CleaningEnv(room, 1, max_steps=300))
    c = path_counters(EpisodeFrames(room, path))
    assert c.distance_m[-1] == pytest.approx(m.distance_m)
    assert (c.rotations[-1], c.collisions[-1]) == (m.rotations, m.collisions)
    assert c.clean_tiles[-1] == round(m.coverage * room.reachable_tiles)
    assert (c.distance_m[0], c.rotations[0], c.clean_tiles[0]) == (0.0, 0, 1)


def test_replay__slider_shows_that_step_and_its_counters():
    gmap = draw("....", "..#.", "....")
    path = [(0, 0, 0), (0, 1, 0), (0, 2, 0), (0, 2, 6), (1, 3, 7), (2, 3, 6)]  # south of (0, 2) is blocked
    box = episode_replay(gmap, path)
    image, label = box.children[1], box.children[2]
    first = image.value
    assert "step 0/5" in label.value and "coverage 1/11" in label.value
    box.slider.value = 4
    assert image.value != first
    assert "step 4/5" in label.value and "rotations 3" in label.value and "collisions 1" in label.value
    assert "distance 1.7 m" in label.value and "coverage 4/11" in label.value


def test_replay__refuses_a_bad_speed():
    with pytest.raises(ValueError, match="fps: expected a positive integer"):
        episode_replay(load_room("empty5x5"), [(0, 0, 0)], fps=0)
