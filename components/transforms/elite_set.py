"""``EliteSet``: the paper's ES, learning only from episodes that finished the room."""

from __future__ import annotations

from typing import ClassVar

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

from components.transforms.ops.common import batch_rows


class EliteSet(Transform):
    """Marks the transitions of truncated episodes so the learner can leave them out.

    Episodes that reach the step cap without cleaning everything are cut off there
    (SPEC section 6); only finished (terminated) episodes are learned from. The cap is the
    env's own ``max_steps`` (500 by default, as the paper); ``max_steps`` here truncates
    earlier too, for an env built with a larger cap.

    At every env step it counts episodes ending (terminated: kept; truncated: dropped):
    ``episodes_kept``, ``episodes_dropped``, ``dropped_fraction`` (``reset_counts()``
    starts over). It adds no key to the env's outputs (with ``max_steps`` it may set
    ``"truncated"`` and ``"done"``).

    On a collected batch (``mark(batch)``, also its ``forward``, so it can sit in a replay
    buffer or a post-processing step): writes ``"elite"`` bool ``[..., T, 1]`` (time is the
    last batch dim, as TorchRL collectors give ``[N, T]``), False on every transition of an
    episode that ends truncated within the batch, True otherwise. It reads only
    ``("next", "done")``, ``("next", "truncated")`` and, if present,
    ``("next", "terminated")``. An episode still open at the batch end is kept by default
    (``drop_open_tails=False``): an episode that spans two batches is only dropped from
    the batch where it ends, unless the learner holds open segments back (the training
    loop does: ``components.training.elite_hold.EliteHold`` keeps each episode's
    transitions until it ends, so a truncated episode is dropped whole), or sets
    ``drop_open_tails=True``, which drops every open tail. ``batch_kept``,
    ``batch_dropped`` and ``batch_open`` count the last marked batch's episodes.

    Args:
        max_steps: also truncate at this many steps (None: the env's cap alone).
        drop_open_tails: mark episodes still open at the batch end as dropped too.
        in_keys: the done, truncated, terminated and step-count keys.
        out_keys: the one mark key.
    """

    #: Its name in run params and tables (``variant.es.<arg>``).
    short_name: ClassVar[str] = "es"

    def __init__(self, max_steps: int | None = None, *, drop_open_tails: bool = False,
                 in_keys: list[str] | None = None, out_keys: list[str] | None = None) -> None:
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int)
                                      or max_steps < 1):
            raise ValueError(f"max_steps: expected None or a positive integer, got {max_steps!r}")
        in_keys = list(in_keys) if in_keys is not None else ["done", "truncated", "terminated", "step_count"]
        out_keys = list(out_keys) if out_keys is not None else ["elite"]
        if len(in_keys) != 4 or len(out_keys) != 1:
            raise ValueError(f"expected 4 in_keys (done, truncated, terminated, step_count) and 1 out_key, "
                             f"got in_keys={in_keys}, out_keys={out_keys}")
        super().__init__(in_keys=in_keys, out_keys=[])
        self.mark_key = out_keys[0]
        self.max_steps = max_steps
        self.drop_open_tails = bool(drop_open_tails)
        self.register_buffer("_kept", torch.zeros((), dtype=torch.int64))
        self.register_buffer("_dropped", torch.zeros((), dtype=torch.int64))
        self.batch_kept = self.batch_dropped = self.batch_open = 0

    # ----------------------------------------------------------------- counts
    @property
    def episodes_kept(self) -> int:
        return int(self._kept)

    @property
    def episodes_dropped(self) -> int:
        return int(self._dropped)

    @property
    def dropped_fraction(self) -> float:
        """Share of ended episodes that were dropped (0.0 before any ended)."""
        total = self.episodes_kept + self.episodes_dropped
        return self.episodes_dropped / total if total else 0.0

    def reset_counts(self) -> None:
        self._kept.zero_()
        self._dropped.zero_()

    # ----------------------------------------------------------------- env side
    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        done_key, trunc_key, term_key, count_key = self.in_keys
        terminated = batch_rows(next_tensordict, term_key)
        truncated = batch_rows(next_tensordict, trunc_key)
        if self.max_steps is not None:
            cut = ~terminated & (batch_rows(next_tensordict, count_key) >= self.max_steps)
            truncated = truncated | cut
            next_tensordict.set(trunc_key, truncated)
            next_tensordict.set(done_key, batch_rows(next_tensordict, done_key) | cut)
        if self._kept.device != terminated.device:
            self._kept, self._dropped = self._kept.to(terminated.device), self._dropped.to(terminated.device)
        # In place: assigning a buffer goes through nn.Module.__setattr__, dearer than the sums.
        self._kept.add_(terminated.sum())
        self._dropped.add_((truncated & ~terminated).sum())
        return next_tensordict

    # ----------------------------------------------------------------- batch side
    def mark(self, batch: TensorDictBase) -> TensorDictBase:
        """Write ``"elite"`` into a collected batch ``[..., T]`` (see the class docstring)."""
        done_key, trunc_key, term_key, _ = self.in_keys
        if batch.batch_dims < 1:
            raise ValueError(f"expected a batch with a time dimension, got batch_size {tuple(batch.batch_size)}")
        nxt = batch.get("next")
        done = batch_rows(nxt, done_key).reshape(*batch.batch_size)
        truncated = batch_rows(nxt, trunc_key).reshape(*batch.batch_size)
        terminated = nxt.get(term_key, None)
        if terminated is not None:
            truncated = truncated & ~terminated.reshape(*batch.batch_size)
        dropped, open_tail = self._dropped_transitions(done, truncated)
        batch.set(self.mark_key, (~dropped).unsqueeze(-1))
        ends = int(done.sum())
        self.batch_dropped = int((done & truncated).sum())
        self.batch_kept = ends - self.batch_dropped
        self.batch_open = int(open_tail.sum())
        return batch

    def _dropped_transitions(self, done: torch.Tensor, truncated: torch.Tensor
                             ) -> tuple[torch.Tensor, torch.Tensor]:
        """Per transition, whether its episode ends truncated (or stays open, if dropped)."""
        t_len = done.shape[-1]
        steps = torch.arange(t_len, device=done.device).expand_as(done)
        end_at = torch.where(done, steps, torch.full_like(steps, t_len))
        next_end = end_at.flip(-1).cummin(-1).values.flip(-1)  # first episode end at or after t
        tail = torch.full((*done.shape[:-1], 1), self.drop_open_tails, dtype=torch.bool, device=done.device)
        dropped = torch.gather(torch.cat((truncated, tail), dim=-1), -1, next_end)
        return dropped, ~done[..., -1]

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.mark(tensordict)
