"""benchmarks/planners/online_quality.py: the online planners' cache and the RL/clone pairing."""

from __future__ import annotations

import json

from benchmarks.planners import online_quality


def test_online_quality__cached_online_planner_is_read_not_played_and_others_are_played(tmp_path):
    oq = online_quality
    cache = tmp_path / "online.json"
    planners = oq.registry_planners(["frontier", "greedy"])
    first = oq.played("smoke", 1, planners, 1, cache, {"frontier"})
    (room,) = first["frontier"]
    assert first["frontier"][room]["cleaned_all"] == 1 and set(first["frontier"][room]) == set(oq.KEPT)
    stored = json.loads(cache.read_text())
    assert list(stored) == ["smoke:1:1:frontier"]  # only the planner named cached is kept
    # A sentinel in the cache shows the second run reads it instead of playing frontier again.
    stored["smoke:1:1:frontier"][room][oq.TIME] = -1.0
    cache.write_text(json.dumps(stored))
    second = oq.played("smoke", 1, planners, 1, cache, {"frontier"})
    assert second["frontier"][room][oq.TIME] == -1.0
    assert second["greedy"][room][oq.TIME] == first["greedy"][room][oq.TIME] > 0
    # Another radius is another key: played, not read.
    third = oq.played("smoke", 4, {"frontier": planners["frontier"]}, 1, cache, {"frontier"})
    assert third["frontier"][room][oq.TIME] > 0 and "smoke:4:1:frontier" in json.loads(cache.read_text())
