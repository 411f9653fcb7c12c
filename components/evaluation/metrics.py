"""Episode metrics (SPEC section 3) and their summary over a planner's episodes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from statistics import fmean

#: A robot state in a path: ``[row, col, heading]``.
PathState = tuple[int, int, int]

#: Cruise speed of a typical home cleaning robot, metres a second: robot vacuums drive at
#: about 0.25-0.35 m/s while cleaning (e.g. iRobot Roomba's top speed is 0.5 m/s and it
#: cleans slower; the ``eval.speed_mps`` default of ``pipeline/conf/config.yaml``).
DEFAULT_SPEED_MPS = 0.3
#: Seconds a 45-degree turn in place takes (``eval.turn_s``): such a robot spins at about
#: 90 degrees a second (wheels ~0.23 m apart turning at ~0.2 m/s: 0.2 / 0.115 rad/s, ~100
#: degrees/s), and it slows, stops and starts again at each turn, so 0.5 s per 45 degrees,
#: turning rather slower than driving (a 45-degree turn costs as much time as 0.15 m).
DEFAULT_TURN_S = 0.5


@dataclass(frozen=True)
class CleaningTime:
    """What a path costs a robot in seconds: ``distance_m / speed_mps + rotations * turn_s``.

    Args:
        speed_mps: driving speed, metres a second (> 0).
        turn_s: seconds a 45-degree turn unit takes (>= 0).

    Raises:
        ValueError: a speed that is not a finite number > 0, or a turn time that is not a
            finite number >= 0.
    """

    speed_mps: float = DEFAULT_SPEED_MPS
    turn_s: float = DEFAULT_TURN_S

    def __post_init__(self) -> None:
        number = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)  # noqa: E731
        if not number(self.speed_mps) or self.speed_mps <= 0:
            raise ValueError(f"speed_mps: expected a number of metres a second > 0, got {self.speed_mps!r}")
        if not number(self.turn_s) or self.turn_s < 0:
            raise ValueError(f"turn_s: expected a number of seconds per 45-degree turn >= 0, got {self.turn_s!r}")

    def seconds(self, distance_m: float, rotations: float) -> float:
        """Seconds to drive ``distance_m`` metres and turn ``rotations`` 45-degree units."""
        return float(distance_m) / self.speed_mps + float(rotations) * self.turn_s


@dataclass(frozen=True)
class EpisodeMetrics:
    """One episode, built from the env's per-step reports (shaping never touches them).

    Attributes:
        steps: steps taken until the episode ended.
        distance_m: metres moved (sum of ``"distance"``).
        rotations: 45-degree turn units (sum of ``"turns"``).
        collisions: steps into an obstacle or the wall.
        revisits: steps that entered a tile already clean (moves that were not new tiles).
        coverage: share of the reachable tiles clean at the end (the start tile counts).
        cleaned_all: whether the episode ended with no dirty tile left (terminated).
        capped: whether it was cut at ``max_steps`` (truncated).
        paper_return: the paper's return: the env's unshaped reward summed over the episode
            (tile rewards: dirty 0, clean -1, obstacle or wall -2; plus -0.5 a 45-degree
            turn, or whatever ``env.rewards`` set); 0 is a perfect episode.
        milestones: for each share of :data:`COVERAGE_MILESTONES`, the ``(distance_m,
            rotations)`` driven until that share of the reachable tiles was first clean,
            or None when it never was (empty: not recorded).
    """

    steps: int
    distance_m: float
    rotations: int
    collisions: int
    revisits: int
    coverage: float
    cleaned_all: bool
    capped: bool
    paper_return: float
    milestones: tuple[tuple[float, int] | None, ...] = ()

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


#: Shares of the reachable tiles whose first time clean is reported: T90, T99 and T100, the
#: times to 90%, 99% and 100% coverage as Explore-Bench (Xu et al., ICRA 2022) and rl-cpp
#: (Jonnarth et al., ICML 2024) report them.
COVERAGE_MILESTONES: tuple[float, ...] = (0.9, 0.99, 1.0)
#: The summary fields of :data:`COVERAGE_MILESTONES`: cleaning time in seconds until each share was clean.
MILESTONE_FIELDS: tuple[str, ...] = ("t90_s", "t99_s", "t100_s")

#: Fields of a planner's summary in ``results.json``, in order (a public contract; fields
#: are only ever added: ``cleaning_time_s`` and ``paper_return`` came after ``capped``,
#: the milestones after ``paper_return``).
SUMMARY_FIELDS: tuple[str, ...] = (
    "planner", "episodes", "cleaned_all", "coverage", "steps", "distance_m", "rotations",
    "collisions", "revisits", "capped", "cleaning_time_s", "paper_return", *MILESTONE_FIELDS, "path",
)


def milestone_seconds(episodes: Sequence[EpisodeMetrics], k: int, time_model: CleaningTime) -> float | None:
    """The mean cleaning time until milestone ``k`` was reached; None when an episode never reached it."""
    marks = [e.milestones[k] if len(e.milestones) > k else None for e in episodes]
    if any(m is None for m in marks):
        return None
    return fmean(time_model.seconds(d, r) for d, r in marks)  # type: ignore[misc]


def summarize(planner: str, episodes: Sequence[EpisodeMetrics], path: Sequence[PathState],
              time_model: CleaningTime | None = None) -> dict[str, object]:
    """A planner's entry of ``results.json``: means over ``episodes``, ``capped`` a count.

    ``t90_s``, ``t99_s``, ``t100_s``: the mean cleaning time (priced by ``time_model``) until
    90%, 99%, 100% of the reachable tiles were clean; None when an episode never got there.

    Args:
        planner: the planner's name.
        episodes: at least one episode.
        path: the first episode's states, start first.
        time_model: prices ``cleaning_time_s`` (default: :class:`CleaningTime`'s defaults).

    Raises:
        ValueError: no episodes.
    """
    if not episodes:
        raise ValueError(f"planner {planner!r}: expected at least one episode, got none")
    time_model = CleaningTime() if time_model is None else time_model
    return {
        "planner": planner,
        "episodes": len(episodes),
        "cleaned_all": fmean(float(e.cleaned_all) for e in episodes),
        "coverage": fmean(e.coverage for e in episodes),
        "steps": fmean(e.steps for e in episodes),
        "distance_m": fmean(e.distance_m for e in episodes),
        "rotations": fmean(e.rotations for e in episodes),
        "collisions": fmean(e.collisions for e in episodes),
        "revisits": fmean(e.revisits for e in episodes),
        "capped": sum(int(e.capped) for e in episodes),
        "cleaning_time_s": fmean(time_model.seconds(e.distance_m, e.rotations) for e in episodes),
        "paper_return": fmean(e.paper_return for e in episodes),
        **{key: milestone_seconds(episodes, k, time_model) for k, key in enumerate(MILESTONE_FIELDS)},
        "path": path.tolist() if hasattr(path, "tolist") else [[int(r), int(c), int(h)] for r, c, h in path],
    }
