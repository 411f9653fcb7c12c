"""Per-planner aggregates over a suite's rooms: how often, how far, how many turns.

The input is one ``results.json`` document per room (``map``, ``lower_bound_m``,
``planners``: each planner's summary). The output has one entry per planner
(:data:`AGGREGATE_FIELDS`, a public contract):

- ``rooms``: rooms the planner ran on; ``rooms_cleaned``: rooms where every episode
  cleaned every reachable tile; ``capped``: episodes cut at the cap (all rooms);
  ``collisions``: collisions of all episodes; ``coverage_mean``: mean coverage.
- ``<ratio>_median`` and ``<ratio>_p90`` over the rooms, for the ratios
  ``distance_vs_bound`` (distance / the room's lower bound), ``distance_vs_zigzag`` and
  ``rotations_vs_zigzag`` (against Zigzag in the same room), and
  ``distance_vs_best_classical`` (against the shortest of the classical planners
  :data:`CLASSICAL` that ran and cleaned the room), and ``cleaning_time_vs_zigzag`` (the
  cleaning time in seconds against Zigzag's in the same room; added after the others, so
  the older fields keep their places), and ``cleaning_time_vs_lane_tour`` (against the
  full-map ``lane_tour``'s in the same room: for an online planner in an evaluation with a
  range sensor, ``env.sensor.radius``, this is the *price of not knowing* the room).
- ``t90_s_median``, ``t99_s_median``, ``t100_s_median``: the median over the rooms of the
  cleaning time until 90%, 99% and 100% of the reachable tiles were clean (a room whose
  episodes did not all get there is left out).

Percentiles interpolate linearly between the closest ranks (numpy's default), so the
median of an even count is the mean of the middle two. A room where a ratio's reference
is missing or zero (no Zigzag, a one-tile room, Zigzag without a turn) is left out of
that ratio; a ratio no room has is ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

#: The planner the ``*_vs_zigzag`` ratios divide by.
REFERENCE = "zigzag"
#: The full-map planner the price of not knowing divides by (``cleaning_time_vs_lane_tour``).
TOUR_REFERENCE = "lane_tour"
#: Planners whose best (shortest, room cleaned) the ``distance_vs_best_classical`` ratio divides by.
CLASSICAL: tuple[str, ...] = ("zigzag", "greedy", "tour", "boustrophedon")
#: Ratios summarised by a median and a 90th percentile.
RATIOS: tuple[str, ...] = ("distance_vs_bound", "distance_vs_zigzag", "rotations_vs_zigzag",
                           "distance_vs_best_classical", "cleaning_time_vs_zigzag", "cleaning_time_vs_lane_tour")
#: Coverage milestones summarised by their median over the rooms (seconds).
MILESTONES: tuple[str, ...] = ("t90_s", "t99_s", "t100_s")
#: Fields of each planner's aggregate, in order (a public contract: fields are only appended).
AGGREGATE_FIELDS: tuple[str, ...] = (
    "planner", "rooms", "rooms_cleaned", "capped", "collisions", "coverage_mean",
    *(f"{ratio}_{stat}" for ratio in RATIOS for stat in ("median", "p90")),
    *(f"{m}_median" for m in MILESTONES),
)

Room = Mapping[str, object]


def percentile(values: Sequence[float], q: float) -> float | None:
    """The ``q``-th percentile (0..100, linear interpolation) of ``values``; ``None`` if empty.

    Raises:
        ValueError: ``q`` outside 0..100.
    """
    if not 0 <= q <= 100:
        raise ValueError(f"q: expected a percentile in 0..100, got {q!r}")
    return float(np.percentile(np.asarray(values, dtype=np.float64), q)) if len(values) else None


def _ratio(value: float, reference: float | None) -> float | None:
    return value / reference if reference else None


def _time_ratio(value: float | None, reference: float | None) -> float | None:
    return None if value is None else _ratio(value, reference)


def _optional(entry: Mapping[str, object] | None, key: str) -> float | None:
    """``entry[key]`` as a float; ``None`` without the entry or the key (results written before it)."""
    value = None if entry is None else entry.get(key)
    return None if value is None else float(value)  # type: ignore[arg-type]


def _best_classical(entries: Mapping[str, Mapping[str, object]], classical: Sequence[str]) -> float | None:
    cleaned = [float(entries[n]["distance_m"]) for n in classical if n in entries and entries[n]["cleaned_all"] == 1]
    return min(cleaned) if cleaned else None


def room_ratios(room: Room, reference: str = REFERENCE,
                classical: Sequence[str] = CLASSICAL) -> dict[str, dict[str, float | None]]:
    """Each planner's :data:`RATIOS` in one room (``None`` where the reference is missing or zero)."""
    entries = {str(p["planner"]): p for p in room["planners"]}  # type: ignore[union-attr]
    ref, tour = entries.get(reference), entries.get(TOUR_REFERENCE)
    best = _best_classical(entries, classical)
    bound = float(room["lower_bound_m"])  # type: ignore[arg-type]
    out: dict[str, dict[str, float | None]] = {}
    for name, p in entries.items():
        distance, rotations = float(p["distance_m"]), float(p["rotations"])
        out[name] = {
            "distance_vs_bound": _ratio(distance, bound),
            "distance_vs_zigzag": _ratio(distance, float(ref["distance_m"]) if ref else None),
            "rotations_vs_zigzag": _ratio(rotations, float(ref["rotations"]) if ref else None),
            "distance_vs_best_classical": _ratio(distance, best),
            "cleaning_time_vs_zigzag": _time_ratio(_optional(p, "cleaning_time_s"), _optional(ref, "cleaning_time_s")),
            "cleaning_time_vs_lane_tour": _time_ratio(_optional(p, "cleaning_time_s"), _optional(tour, "cleaning_time_s")),
        }
    return out


def _summary(name: str, entries: Sequence[Mapping[str, object]],
             ratios: Sequence[Mapping[str, float | None]]) -> dict[str, object]:
    out: dict[str, object] = {
        "planner": name,
        "rooms": len(entries),
        "rooms_cleaned": sum(1 for p in entries if p["cleaned_all"] == 1),
        "capped": sum(int(p["capped"]) for p in entries),
        "collisions": int(round(sum(float(p["collisions"]) * int(p["episodes"]) for p in entries))),
        "coverage_mean": float(np.mean([float(p["coverage"]) for p in entries])),
    }
    for ratio in RATIOS:
        values = [r[ratio] for r in ratios if r[ratio] is not None]
        out[f"{ratio}_median"] = percentile(values, 50)  # type: ignore[arg-type]
        out[f"{ratio}_p90"] = percentile(values, 90)  # type: ignore[arg-type]
    for mark in MILESTONES:
        out[f"{mark}_median"] = percentile([v for p in entries if (v := _optional(p, mark)) is not None], 50)
    return out


def aggregate(rooms: Sequence[Room], reference: str = REFERENCE,
              classical: Sequence[str] = CLASSICAL) -> list[dict[str, object]]:
    """One aggregate per planner (in order of first appearance) over ``rooms``.

    Args:
        rooms: one ``results.json`` document per room (``path`` fields are not needed).
        reference: the planner of the ``*_vs_zigzag`` ratios.
        classical: the planners of the ``distance_vs_best_classical`` ratio.

    Raises:
        ValueError: no rooms.
    """
    if not rooms:
        raise ValueError("rooms: expected at least one room's results, got none")
    entries: dict[str, list[Mapping[str, object]]] = {}
    ratios: dict[str, list[Mapping[str, float | None]]] = {}
    for room in rooms:
        per_room = room_ratios(room, reference, classical)
        for p in room["planners"]:  # type: ignore[union-attr]
            name = str(p["planner"])
            entries.setdefault(name, []).append(p)
            ratios.setdefault(name, []).append(per_room[name])
    return [_summary(name, entries[name], ratios[name]) for name in entries]


def aggregate_metrics(aggregates: Sequence[Mapping[str, object]], prefix: str = "suite") -> dict[str, float]:
    """The aggregates as flat metrics ``<prefix>/<planner>/<field>`` (``None`` values left out)."""
    return {f"{prefix}/{a['planner']}/{key}": float(value)  # type: ignore[arg-type]
            for a in aggregates for key, value in a.items() if key != "planner" and value is not None}
