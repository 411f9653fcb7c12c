"""Every planner cleans every built-in room and generated rooms; Zigzag is exact on a rectangle;
the tour is between the lower bound and greedy; planners are TorchRL policies."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.env.maps.rooms import BUILTIN_ROOMS, load_room
from components.evaluation.runner import evaluate_planner, run_episodes
from components.planners.base import PlannerContext
from components.planners.greedy import GreedyPlanner
from components.planners.random import RandomPlanner
from components.planners.tours.tour import TourPlanner
from components.planners.zigzag import ZigzagPlanner
from conftest import draw

E, NE, N, NW, W, SW, S, SE = range(8)


@pytest.fixture(scope="module")
def tour_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("tours")


def _run(planner, gmap: GridMap, episodes: int = 1, cap_per_tile: int = 50, **env_kw):
    cap = max(10, cap_per_tile * gmap.reachable_tiles)
    env_kw.setdefault("block_corner_cutting", gmap.block_corner_cutting)
    return evaluate_planner(planner, lambda n: CleaningEnv(gmap, n, max_steps=cap, seed=0, **env_kw), episodes)


def _generated(seed: int, bcc: bool = False) -> GridMap:
    return generate_room(seed, height=(6, 14), width=(9, 17), partitions=(0, 2), furniture_density=0.15,
                         block_corner_cutting=bcc)


GENERATED = [(0, False), (1, False), (2, True), (3, False), (4, True)]


def _planners(tour_dir, bcc: bool = False):
    return [ZigzagPlanner(bcc), GreedyPlanner(bcc), TourPlanner(bcc, cache_dir=tour_dir)]


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_deterministic_planners__clean_every_builtin_room(name, tour_dir):
    room = load_room(name)
    for planner in _planners(tour_dir):
        (ep,) = _run(planner, room).episodes
        assert ep.cleaned_all and ep.coverage == 1.0 and not ep.capped, (name, type(planner).__name__)
        assert ep.collisions == 0
        assert ep.distance_m >= room.lower_bound_m - 1e-9


@pytest.mark.parametrize("seed,bcc", GENERATED)
def test_deterministic_planners__clean_generated_rooms_with_both_diagonal_rules(seed, bcc, tour_dir):
    room = _generated(seed, bcc)
    assert room.height != room.width or seed  # mostly non-square
    for planner in _planners(tour_dir, bcc):
        (ep,) = _run(planner, room).episodes
        assert ep.cleaned_all and ep.collisions == 0, (seed, bcc, type(planner).__name__)


@pytest.mark.parametrize("gmap", [load_room("empty5x5"), load_room("kitchen12x8"),
                                  draw("......#", "..#....", "...#...", start=(2, 6), heading=W)],
                         ids=["empty5x5", "kitchen12x8", "drawn3x7"])
def test_random__cleans_small_rooms_given_enough_steps(gmap):
    result = _run(RandomPlanner(seed=3), gmap, episodes=3, cap_per_tile=200)
    assert all(ep.cleaned_all for ep in result.episodes)
    assert all(ep.collisions > 0 for ep in result.episodes)


def test_random__a_pure_bounce_is_trapped_on_an_empty_square():
    # From a corner a pure bounce only runs along the walls and the diagonals (why ``wander``).
    room = load_room("empty5x5")
    result = _run(RandomPlanner(seed=0, wander=0.0), room, episodes=2, cap_per_tile=40)
    assert all(ep.capped and ep.coverage == pytest.approx(21 / 25) for ep in result.episodes)
    assert {(r, c) for r, c, _ in result.path}.isdisjoint({(1, 2), (2, 1), (2, 3), (3, 2)})


def test_random__seeded_and_episodes_differ():
    room = load_room("kitchen12x8")
    a = _run(RandomPlanner(seed=7), room, episodes=2)
    b = _run(RandomPlanner(seed=7), room, episodes=2)
    c = _run(RandomPlanner(seed=8), room, episodes=2)
    assert a.episodes == b.episodes and a.path == b.path
    assert a.path != c.path
    assert a.episodes[0] != a.episodes[1]


def test_random__goes_straight_until_blocked_then_turns_away():
    gmap = draw(".....", ".....", start=(0, 0), heading=E)
    path = _run(RandomPlanner(seed=0, wander=0.0), gmap, cap_per_tile=2).path
    assert [s[:2] for s in path[:5]] == [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4)]
    assert path[5][2] != E  # at the wall: a new heading


@pytest.mark.parametrize("h,w", [(4, 7), (7, 4), (1, 6), (3, 3)])
def test_zigzag__empty_rectangle_is_exact(h, w):
    gmap = GridMap(np.zeros((h, w), dtype=bool), (0, 0), E, "rect")
    result = _run(ZigzagPlanner(), gmap)
    (ep,) = result.episodes
    assert ep.steps == h * w - 1 and ep.cleaned_all
    assert ep.distance_m == pytest.approx((h * w - 1) * 0.5)
    assert ep.rotations == 4 * (h - 1)  # E->S and S->W (or W->S, S->E): 2 + 2 units a row change
    assert ep.collisions == 0 and ep.revisits == 0
    expected = [(0, 0, E)]
    for r in range(h):
        cols = range(1, w) if r == 0 else (range(w) if r % 2 == 0 else range(w - 1, -1, -1))
        if r > 0:
            expected.append((r, w - 1 if r % 2 else 0, S))
            cols = list(cols)[1:]
        expected += [(r, c, E if r % 2 == 0 else W) for c in cols]
    assert list(result.path) == expected


def test_zigzag__sweeps_rows_from_a_start_facing_north_at_the_bottom():
    gmap = GridMap(np.zeros((3, 5), dtype=bool), (2, 4), N, "rect")
    result = _run(ZigzagPlanner(), gmap)
    (ep,) = result.episodes
    assert ep.steps == 14 and ep.rotations == 2 + 4 * 2  # first turn N->W, then two row changes
    assert [s[:2] for s in result.path[:6]] == [(2, 4), (2, 3), (2, 2), (2, 1), (2, 0), (1, 0)]


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_tour__between_the_lower_bound_and_greedy(name, tour_dir):
    room = load_room(name)
    (tour,) = _run(TourPlanner(cache_dir=tour_dir), room).episodes
    (greedy,) = _run(GreedyPlanner(), room).episodes
    assert room.lower_bound_m - 1e-9 <= tour.distance_m <= greedy.distance_m + 1e-9
    assert tour.distance_m <= 1.01 * room.lower_bound_m + 1.0  # near-optimal: within 1 % + 1 m


def test_tour__cached_on_disk_and_reused(tmp_path):
    room = load_room("lshaped14x18")
    first = TourPlanner(cache_dir=tmp_path)
    a = _run(first, room)
    files = list(tmp_path.glob("*.json"))
    assert len(files) == 1
    doc = json.loads(files[0].read_text())
    assert doc["format"] == "cleaning-robot-tour/1" and len(doc["order"]) == room.reachable_tiles
    assert doc["order"][0] == list(room.start)
    second = TourPlanner(cache_dir=tmp_path)
    b = _run(second, room)
    (plan,) = second.plans.values()
    assert plan.cached and a.path == b.path
    assert plan.lower_bound_m == room.lower_bound_m and plan.gap >= 0


def test_tour__a_corrupt_cache_file_is_solved_again(tmp_path):
    room = load_room("kitchen12x8")
    _run(TourPlanner(cache_dir=tmp_path), room)
    (file,) = tmp_path.glob("*.json")
    file.write_text("{not json")
    planner = TourPlanner(cache_dir=tmp_path)
    (ep,) = _run(planner, room).episodes
    assert ep.cleaned_all and not next(iter(planner.plans.values())).cached


def test_tour__random_starts_solve_per_start_and_still_clean(tour_dir):
    room = load_room("bedroom10x14")
    planner = TourPlanner(cache_dir=tour_dir)
    result = _run(planner, room, episodes=3, start="random")
    assert all(ep.cleaned_all for ep in result.episodes)
    assert len(planner.plans) == 3


def test_greedy__first_move_needs_no_turn_when_a_tie_allows():
    gmap = draw(".......", ".......", start=(0, 3), heading=W)
    path = _run(GreedyPlanner(), gmap).path
    assert path[1] == (0, 2, W)


def test_planners__are_torchrl_policies_on_a_batch_of_two_maps(tour_dir):
    maps = [load_room("kitchen12x8"), _generated(5)]
    env = CleaningEnv(maps, 4, max_steps=2000, seed=0)
    for planner in [*_planners(tour_dir), RandomPlanner(0)]:
        rollout = env.rollout(60, planner, break_when_any_done=False)
        assert rollout["action"].dtype == torch.int64 and rollout["action"].shape == (4, 60)
    greedy = GreedyPlanner()
    rollout = env.rollout(3000, greedy, break_when_all_done=True, break_when_any_done=False)
    assert rollout["next", "terminated"].any(-2).all()  # every row finished its room


def test_planners__from_context_and_bad_arguments():
    ctx = PlannerContext(block_corner_cutting=True, seed=5)
    assert RandomPlanner.from_context(ctx).seed == 5
    assert ZigzagPlanner.from_context(ctx).block_corner_cutting
    assert TourPlanner.from_context(ctx, max_trials=10, disk_cache=False).settings.max_trials == 10
    with pytest.raises(TypeError, match="seed: expected an int"):
        RandomPlanner(seed="x")
    with pytest.raises(ValueError, match="wander: expected a probability"):
        RandomPlanner(wander=1.5)
    with pytest.raises(ValueError, match="max_trials: expected an integer >= 1"):
        TourPlanner(max_trials=0)
    with pytest.raises(ValueError, match="expected a tensordict of batch shape"):
        GreedyPlanner()(CleaningEnv(load_room("empty5x5"), 1).reset()[0])


@pytest.mark.slow
@pytest.mark.parametrize("gmap", [load_room(n) for n in BUILTIN_ROOMS] + [_generated(s, b) for s, b in GENERATED],
                         ids=list(BUILTIN_ROOMS) + [f"generated{s}" for s, _ in GENERATED])
def test_random__cleans_every_room_given_enough_steps(gmap):
    (ep,) = _run(RandomPlanner(seed=0, block_corner_cutting=gmap.block_corner_cutting), gmap,
                 cap_per_tile=200).episodes
    assert ep.cleaned_all, (gmap.name, ep.steps, ep.coverage)


class _Fixed(torch.nn.Module):
    """A driver that always takes one action."""

    def __init__(self, action: int) -> None:
        super().__init__()
        self.action = action

    def forward(self, td):
        return td.set("action", torch.full(td.batch_size, self.action, dtype=torch.int64))


def test_tour_recover_order__off_its_plan_it_heads_for_its_orders_first_dirty_tile(tmp_path):
    from components.training.imitation.dagger import collect_on_policy

    room = draw("......", "......", "......", start=(0, 0))
    planner = TourPlanner(cache_dir=tmp_path, recover="order")
    env = CleaningEnv(room, 1, max_steps=40, seed=0)
    plan = planner.plan_episode(planner.graph_for(np.zeros(room.obstacles.shape, np.int8))[0],
                                np.zeros(room.obstacles.shape, np.int8), (0, 0, 0))
    order = plan.order
    # Drive two steps south (off any tour of this room that starts east), then read the labels.
    demos = collect_on_policy(env, _Fixed(S), planner, keys=("position",), max_steps=3)
    positions = [tuple(p) for p in demos["position"].tolist()]
    assert positions == [(0, 0), (1, 0), (2, 0)]  # the driver's states, not the planner's
    first = demos["action"][0].item()
    assert first == plan.actions[0]  # on its plan: the tour's own first move
    # At (2, 0), after (1, 0) and (2, 0) were cleaned out of order: the first dirty tile of the order.
    grid = np.zeros(room.obstacles.shape, dtype=bool)
    for tile in [(0, 0), (1, 0), (2, 0)]:
        grid[tile] = True
    target = next(t for t in order if not grid[t])
    label = demos["action"][2].item()
    graph = planner.graph_for(np.zeros(room.obstacles.shape, np.int8))[0]
    assert label == graph.plan_to(target, (2, 0), S)[0]


def test_tour_recover__unknown_mode_names_the_options():
    with pytest.raises(ValueError, match=r"recover: expected one of \['greedy', 'order'\]"):
        TourPlanner(recover="nearest")


def test_planners__a_takeover_mid_episode_on_another_map_rebuilds_the_graph():
    # The layout key is checked only when the robot is not where the planner's last action took
    # it (a per-step key cost O(H*W), 2 ms a step at 3000x3000): here another env, same map_id 0,
    # handed over after 3 steps of someone else.
    planner = GreedyPlanner()
    env_a = CleaningEnv(draw("......", "......", "......"), 1, max_steps=100)
    td = env_a.reset()
    for _ in range(4):
        td = env_a.step(planner(td))["next"]
    room_b = draw("..#...", "..#...", "......", start=(2, 5))
    env_b = CleaningEnv(room_b, 1, max_steps=100)
    td_b = env_b.reset()
    for action in (W, W, N):
        td_b["action"] = torch.tensor([action])
        td_b = env_b.step(td_b)["next"]
    planner(td_b)
    assert np.array_equal(planner._rows[0].graph.obstacles, room_b.obstacles)
    [metrics], _ = run_episodes(planner, env_b)
    assert metrics.coverage == 1.0
