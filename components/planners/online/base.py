"""The common base of the online planners: TorchRL policies that see only the known map.

An online planner reads ``"known"`` (the env's known map with a range sensor, see
``docs/sensor.md``), ``"position"``, ``"heading"`` and, when present, ``"step_count"`` and
``"done"`` of a batched tensordict ``[N]``, and writes ``"action"`` int64 ``[N]``. It never
reads ``"grid"`` (the truth) nor ``"dirty_left"`` (a count of the truth) while the env has a
sensor; on an env without one it reads ``"grid"`` as its known map, which is then the whole
map. ``tests/planners/online/test_honesty.py`` checks that changing tiles the robot has not
seen leaves every action until they come into view the same.

:class:`OnlinePlanner` loops over the rows and keeps per row a plan (the remaining
actions) and the state and step the robot is expected in next. A plan is dropped, and
:meth:`OnlinePlanner.new_plan` asked for the next one, when it is used up, when the robot
is not where the plan expects it (a reset, a bump, someone else moved it) and, for
planners that ask for it (``replan_on_growth``), when the known map has grown: a new tile
was seen (the count of unknown tiles, one vectorised count over the batch a step).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from components.env.constants import DELTAS, OBSTACLE, UNKNOWN
from components.planners.base import PlannerContext, State, as_batch
from components.planners.online.search import Scratch
from components.planners.tours.lanes import turn_cost_units


@dataclass
class OnlineRow:
    """Per-row memory of an :class:`OnlinePlanner`.

    Attributes:
        plan: remaining actions, next last (``plan.pop()`` gives the next one).
        expect: the state the next plan action is meant to be taken from (None: unsure,
            the last move entered an unknown tile).
        step: the ``"step_count"`` the next call is expected at.
        unknown: the count of unknown tiles when the plan was made.
        memo: planner-specific values (sweep direction, a lane plan, ...).
    """

    plan: list[int] = field(default_factory=list)
    expect: State | None = None
    step: int = 0
    unknown: int = -1
    memo: dict[str, Any] = field(default_factory=dict)


def expected_state(known: np.ndarray, state: State, action: int) -> State | None:
    """Where ``action`` takes the robot as far as ``known`` tells: None when it enters an unknown tile."""
    r, c, _ = state
    nr, nc = r + DELTAS[action][0], c + DELTAS[action][1]
    h, w = known.shape
    if not (0 <= nr < h and 0 <= nc < w) or known[nr, nc] == OBSTACLE:
        return (r, c, action)
    return None if known[nr, nc] == UNKNOWN else (nr, nc, action)


def known_batch(td: TensorDictBase) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None,
                                             np.ndarray | None]:
    """``known [N,H,W]`` (the grid without a sensor), ``position``, ``heading``, ``step_count``, ``done``.

    Raises:
        ValueError: a tensordict without a batch dimension or without the env's keys.
    """
    key = "known" if "known" in td.keys() else "grid"
    known, pos, heading, steps, done = as_batch(td, key, " ('known' with a sensor)")
    return np.ascontiguousarray(known), pos, heading, steps, done


class OnlinePlanner(TensorDictModuleBase):
    """Base of the online planners: per-row plans, replanned on a new state or a grown map.

    Subclasses implement :meth:`new_plan`. A row that is done, or whose known map holds
    nothing left to clean or explore (:meth:`new_plan` returns no action), keeps its heading.

    Args:
        block_corner_cutting: the env's diagonal rule.
        speed_mps, turn_s: the cleaning time the searches price (``eval.speed_mps``, ``eval.turn_s``).
    """

    in_keys = ["known", "position", "heading", "step_count"]
    out_keys = ["action"]
    #: The same start and room always give the same episode (the runner may replicate it).
    deterministic: bool = True
    #: Seen only the known map (reports mark it online).
    online: bool = True
    #: Drop the plan whenever a new tile has been seen.
    replan_on_growth: bool = False

    def __init__(self, block_corner_cutting: bool = False, speed_mps: float = 0.3, turn_s: float = 0.5) -> None:
        super().__init__()
        self.block_corner_cutting = bool(block_corner_cutting)
        self.turn_units = turn_cost_units(speed_mps, turn_s)
        self.scratch = Scratch()
        self._rows: dict[int, OnlineRow] = {}
        #: Calls of :meth:`new_plan` since the last :meth:`reset` (what replanning costs).
        self.plans_made = 0

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "OnlinePlanner":
        """The planner for an evaluation described by ``ctx`` (the config registry's factory)."""
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def reset(self) -> None:
        """Forget every row (the next call starts afresh)."""
        self._rows.clear()
        self.plans_made = 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        known, pos, heading, steps, done = known_batch(tensordict)
        unknown = (known == UNKNOWN).sum(axis=(1, 2))
        action = heading.astype(np.int64).copy()
        for i in range(known.shape[0]):
            if done is not None and done[i]:
                continue
            state = (int(pos[i, 0]), int(pos[i, 1]), int(heading[i]))
            step = -1 if steps is None else int(steps[i])
            action[i] = self._act(i, known[i], state, step, int(unknown[i]))
        tensordict.set("action", torch.as_tensor(action, device=tensordict.device))
        return tensordict

    def _act(self, i: int, known: np.ndarray, state: State, step: int, unknown: int) -> int:
        row = self._rows.get(i)
        if row is None or step == 0 or (step >= 0 and step != row.step):
            row = self._rows[i] = OnlineRow()
            self.start_episode(row, known, state)
        stale = not row.plan or row.expect != state or (unknown != row.unknown and self.wants_replan(row, step))
        if stale:
            self.plans_made += 1
            plan = self.new_plan(row, known, state)
            row.unknown, row.memo["planned_at"] = unknown, step
            if not plan:
                row.plan, row.expect, row.step = [], None, step + 1
                return state[2]
            row.plan = list(reversed(plan))
        a = row.plan.pop()
        row.expect = expected_state(known, state, a)
        row.step = step + 1
        return a

    def wants_replan(self, row: OnlineRow, step: int) -> bool:
        """Whether a plan still being followed is dropped now that the known map has grown."""
        return self.replan_on_growth

    def start_episode(self, row: OnlineRow, known: np.ndarray, state: State) -> None:
        """Hook: a row starts a new episode (or is seen first) in ``state``; ``row.memo`` is empty."""

    def new_plan(self, row: OnlineRow, known: np.ndarray, state: State) -> list[int]:
        """The next actions from ``state`` on the row's known map (empty: nothing left it knows of)."""
        raise NotImplementedError(f"{type(self).__name__} must implement new_plan")
