"""Episode metrics (SPEC section 3) and their summary over a planner's episodes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from statistics import fmean

#: A robot state in a path: ``[row, col, heading]``.
PathState = tuple[int, int, int]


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
    """

    steps: int
    distance_m: float
    rotations: int
    collisions: int
    revisits: int
    coverage: float
    cleaned_all: bool
    capped: bool

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


#: Fields of a planner's summary in ``results.json``, in order (a public contract).
SUMMARY_FIELDS: tuple[str, ...] = (
    "planner", "episodes", "cleaned_all", "coverage", "steps", "distance_m", "rotations",
    "collisions", "revisits", "capped", "path",
)


def summarize(planner: str, episodes: Sequence[EpisodeMetrics], path: Sequence[PathState]) -> dict[str, object]:
    """A planner's entry of ``results.json``: means over ``episodes``, ``capped`` a count.

    Args:
        planner: the planner's name.
        episodes: at least one episode.
        path: the first episode's states, start first.

    Raises:
        ValueError: no episodes.
    """
    if not episodes:
        raise ValueError(f"planner {planner!r}: expected at least one episode, got none")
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
        "path": path.tolist() if hasattr(path, "tolist") else [[int(r), int(c), int(h)] for r, c, h in path],
    }
