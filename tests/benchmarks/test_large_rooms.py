"""``benchmarks/reliability/large_rooms.py``: its zigzag case plays through today's evaluation runner."""

from __future__ import annotations

import components
from benchmarks.reliability.large_rooms import _ZigzagCase
from components.env.maps.loader import load_map


def test_large_rooms__zigzag_case_plays_episodes_through_the_runner_step():
    # The runner's tally gained an argument (each row's reachable tiles, for T90/T99) and this
    # case, which no other test runs, broke with a TypeError; kitchen12x8 is cleaned in ~100 steps.
    room = load_map("kitchen12x8")
    case = _ZigzagCase(components, room)
    assert case.tally.reachable.tolist() == [room.reachable_tiles]
    steps = 0
    while case.tally.alive.any() and steps < 1000:
        case.step()
        steps += 1
    assert case.tally.terminated.tolist() == [True]  # zigzag cleaned the room, the tally saw it end
    assert room.reachable_tiles - 1 <= steps < 1000
