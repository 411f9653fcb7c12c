"""The runner: metrics equal an independent replay of the path, K episodes as K rows, caps."""

from __future__ import annotations

import gc
import math
import weakref

import numpy as np
import pytest
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.env.maps.rooms import load_room
from components.evaluation.metrics import EpisodeMetrics, summarize
from components.evaluation.path_array import PathArray
from components.evaluation.runner import evaluate_planner, run_episodes
from components.planners.greedy import GreedyPlanner
from components.planners.random import RandomPlanner
from components.planners.tours.tour import TourPlanner
from components.planners.zigzag import ZigzagPlanner
from conftest import draw

# 8 headings counter-clockwise from east, as (d_row, d_col): written out here, not imported,
# so the replay is independent of the code under test.
MOVES = [(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)]


def replay(gmap: GridMap, path, bcc: bool = False) -> dict[str, float]:
    """Re-derive the metrics of ``path`` from SPEC sections 1-3 alone."""
    h, w = gmap.shape
    blocked = lambda r, c: not (0 <= r < h and 0 <= c < w) or bool(gmap.obstacles[r, c])  # noqa: E731
    clean = {tuple(path[0][:2])}
    out = {"distance_m": 0.0, "rotations": 0, "collisions": 0, "revisits": 0}
    for (r, c, head), (nr, nc, a) in zip(path, path[1:]):
        d = abs(a - head) % 8
        out["rotations"] += min(d, 8 - d)
        tr, tc = r + MOVES[a][0], c + MOVES[a][1]
        diagonal = MOVES[a][0] != 0 and MOVES[a][1] != 0
        stop = blocked(tr, tc) or (bcc and diagonal and (blocked(r, tc) or blocked(tr, c)))
        assert (nr, nc) == ((r, c) if stop else (tr, tc)), f"illegal step {(r, c, head)} -> {(nr, nc, a)}"
        if stop:
            out["collisions"] += 1
            continue
        out["distance_m"] += 0.5 * math.sqrt(2.0) if diagonal else 0.5
        out["revisits"] += (nr, nc) in clean
        clean.add((nr, nc))
    out["coverage"] = len(clean) / gmap.reachable_tiles
    out["steps"] = len(path) - 1
    return out


def _env(gmap: GridMap, cap: int, **kw):
    return lambda n: CleaningEnv(gmap, n, max_steps=cap, seed=0, block_corner_cutting=gmap.block_corner_cutting,
                                 **kw)


ROOMS = {
    "office16x24": load_room("office16x24"),
    "generated": generate_room(11, height=9, width=15, partitions=1, furniture_density=0.2),
    "generated_bcc": generate_room(12, height=13, width=8, partitions=2, furniture_density=0.15,
                                   block_corner_cutting=True),
}


@pytest.mark.parametrize("room", list(ROOMS))
@pytest.mark.parametrize("make", [lambda b: RandomPlanner(1, block_corner_cutting=b), ZigzagPlanner,
                                  GreedyPlanner, lambda b: TourPlanner(b, disk_cache=False)],
                         ids=["random", "zigzag", "greedy", "tour"])
def test_reported_metrics_equal_an_independent_replay_of_the_path(room, make):
    gmap = ROOMS[room]
    bcc = gmap.block_corner_cutting
    result = evaluate_planner(make(bcc), _env(gmap, 10 * gmap.reachable_tiles), 1)
    (ep,) = result.episodes
    ref = replay(gmap, result.path, bcc)
    assert ep.steps == ref["steps"]
    assert ep.distance_m == pytest.approx(ref["distance_m"], abs=1e-3)
    assert ep.rotations == ref["rotations"] and ep.collisions == ref["collisions"]
    assert ep.revisits == ref["revisits"]
    assert ep.coverage == pytest.approx(ref["coverage"])
    assert ep.cleaned_all == (ref["coverage"] == 1.0) and ep.capped != ep.cleaned_all


def test_k_episodes_run_as_k_rows_and_the_deterministic_shortcut_agrees():
    room = load_room("kitchen12x8")
    rows = evaluate_planner(GreedyPlanner(), _env(room, 2000), 3, replicate=False)
    once = evaluate_planner(GreedyPlanner(), _env(room, 2000), 3)
    assert len(rows.episodes) == len(once.episodes) == 3
    assert rows.episodes == once.episodes and rows.path == once.path


def test_random_starts_give_different_episodes_and_the_path_is_the_first_row():
    room = load_room("bedroom10x14")
    result = evaluate_planner(ZigzagPlanner(), _env(room, 3000, start="random"), 3)
    assert len({ep.steps for ep in result.episodes} | {ep.rotations for ep in result.episodes}) > 1
    env = _env(room, 3000, start="random")(3)
    episodes, path = run_episodes(ZigzagPlanner(), env)
    assert episodes == list(result.episodes) and tuple(path) == result.path
    assert all(ep.cleaned_all for ep in episodes)


def test_capped_episodes_are_counted_with_partial_coverage():
    room = load_room("living20")
    result = evaluate_planner(RandomPlanner(0), _env(room, 40), 2)
    summary = result.summary()
    assert summary["capped"] == 2 and summary["cleaned_all"] == 0.0 and summary["steps"] == 40
    assert 0 < summary["coverage"] < 1
    assert len(summary["path"]) == 41


def test_finished_rows_stop_counting_while_others_go_on():
    maps = [draw("...", start=(0, 0)), draw("......", "......", start=(0, 0))]
    env = CleaningEnv(maps, 2, max_steps=100, seed=0)
    episodes, path = run_episodes(GreedyPlanner(), env)
    assert [ep.steps for ep in episodes] == [2, 11]
    assert [ep.distance_m for ep in episodes] == [pytest.approx(1.0), pytest.approx(5.5)]
    assert len(path) == 3 and path[-1][:2] == (0, 2)


def test_a_transformed_env_is_accepted_and_gives_the_same_metrics():
    from torchrl.envs import RewardSum  # any transform: the report keys pass through

    room = load_room("empty5x5")
    base = _env(room, 100)(1)
    plain, _ = run_episodes(ZigzagPlanner(), base)
    wrapped, _ = run_episodes(ZigzagPlanner(), TransformedEnv(_env(room, 100)(1), RewardSum()))
    assert plain == wrapped
    with pytest.raises(TypeError, match="expected a CleaningEnv"):
        run_episodes(ZigzagPlanner(), object())


def test_summarize_means_and_bad_input():
    eps = [EpisodeMetrics(10, 5.0, 4, 1, 2, 1.0, True, False, -4.0),
           EpisodeMetrics(20, 7.0, 6, 3, 4, 0.5, False, True, -13.0)]
    s = summarize("x", eps, [(0, 0, 0), (0, 1, 0)])
    assert s["episodes"] == 2 and s["cleaned_all"] == 0.5 and s["coverage"] == 0.75 and s["steps"] == 15
    assert s["distance_m"] == 6.0 and s["rotations"] == 5 and s["collisions"] == 2 and s["revisits"] == 3
    assert s["capped"] == 1 and s["path"] == [[0, 0, 0], [0, 1, 0]]
    assert s["cleaning_time_s"] == pytest.approx(6.0 / 0.3 + 5 * 0.5) and s["paper_return"] == -8.5
    with pytest.raises(ValueError, match="expected at least one episode"):
        summarize("x", [], [])
    with pytest.raises(ValueError, match="episodes: expected a positive integer"):
        evaluate_planner(GreedyPlanner(), _env(load_room("empty5x5"), 10), 0)
    assert np.isfinite(s["distance_m"])


class _Watching:
    """A planner that keeps a weak reference to every tensordict it is handed."""

    def __init__(self, planner) -> None:
        self.planner, self.seen = planner, []

    def reset(self) -> None:
        self.planner.reset()

    def __call__(self, td):
        self.seen.append(weakref.ref(td))
        return self.planner(td)


def test_runner__old_step_states_are_freed_during_the_episode():
    watcher = _Watching(ZigzagPlanner())
    episodes, path = run_episodes(watcher, _env(load_room("living20"), 2000)(1))
    gc.collect()
    alive = sum(ref() is not None for ref in watcher.seen)
    # Only the states the caller may still hold (none) or the last step's survive; before the
    # fix every step's tensordict (a full grid each) stayed chained to the reset one.
    assert len(watcher.seen) == episodes[0].steps > 300 and alive <= 1
    assert isinstance(path, PathArray) and path.array.dtype == np.int32 and path.array.shape == (len(path), 3)


def test_runner__a_one_tile_room_is_clean_at_the_start_after_zero_steps():
    (ep,) = evaluate_planner(GreedyPlanner(), _env(draw("."), 10), 1).episodes
    assert (ep.steps, ep.collisions, ep.distance_m, ep.coverage, ep.cleaned_all, ep.capped) == \
        (0, 0, 0.0, 1.0, True, False)
    boxed = draw("#.#", "###", start=(0, 1))  # a start no move can leave
    episodes, path = run_episodes(ZigzagPlanner(), CleaningEnv([boxed, draw("..")], 2, max_steps=10, seed=0))
    assert [ep.steps for ep in episodes] == [0, 1] and episodes[0].cleaned_all and list(path) == [(0, 1, 0)]
