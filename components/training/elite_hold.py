"""The paper's elite set across batches: each env's transitions wait until its episode ends.

A collector batch ``[N, T]`` cuts episodes at its edges: with 512 envs and 8192 frames a
batch each env advances only 16 steps, so an episode cut at the 500-step cap spans some 31
batches. Marking the truncated episode inside one batch (``EliteSet.mark``) leaves its
first 30 fragments in the learning updates. ``EliteHold`` keeps every transition back
until its episode has ended: a terminated episode is released whole (also the parts
collected in earlier batches), a truncated one is dropped whole (SPEC section 6).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey


class EliteHold:
    """Holds transitions per episode and releases only episodes that finished the room.

    Call it with each collected batch ``[N, T]`` (time last, as TorchRL collectors give);
    it returns the released transitions as one ``[1, L]`` sequence, episode after episode,
    each in time order and ending ``done`` (so GAE sees each as a whole trajectory and
    bootstraps nothing across episodes). Transitions of episodes still open stay held.

    After each call: ``batch_kept`` / ``batch_dropped`` (episodes that ended this batch),
    ``batch_released`` / ``batch_discarded`` (transitions), ``held`` (transitions waiting).
    Totals: ``episodes_kept``, ``episodes_dropped``, ``transitions_dropped``.

    Args:
        n_envs: the batch's env count ``N``.
        done_key, truncated_key, terminated_key: the keys under ``"next"`` that end episodes.
    """

    def __init__(self, n_envs: int, *, done_key: str = "done", truncated_key: str = "truncated",
                 terminated_key: str = "terminated") -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"n_envs: expected a positive integer, got {n_envs!r}")
        self.n_envs = n_envs
        self.keys = (done_key, truncated_key, terminated_key)
        self._episode = torch.zeros(n_envs, dtype=torch.int64)
        self._held: dict[NestedKey, torch.Tensor] = {}
        self._held_uid = torch.zeros(0, dtype=torch.int64)
        self.episodes_kept = self.episodes_dropped = self.transitions_dropped = 0
        self.batch_kept = self.batch_dropped = self.batch_released = self.batch_discarded = 0

    @property
    def held(self) -> int:
        return int(self._held_uid.numel())

    def _flags(self, batch: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        done_key, trunc_key, term_key = self.keys
        shape = batch.batch_size
        done = batch.get(("next", done_key)).reshape(shape)
        truncated = batch.get(("next", trunc_key)).reshape(shape)
        terminated = batch.get(("next", term_key), None)
        if terminated is not None:
            truncated = truncated & ~terminated.reshape(shape)
        return done, truncated & done

    def _uids(self, done: torch.Tensor) -> torch.Tensor:
        """A number per transition naming its episode: ``episode * N + env``, unique per episode."""
        before = done.long().cumsum(-1) - done.long()  # episodes ended earlier in this batch
        episode = self._episode.to(done.device).unsqueeze(-1) + before
        env = torch.arange(self.n_envs, device=done.device).unsqueeze(-1)
        return episode * self.n_envs + env

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        """Take a batch ``[N, T]``; return the transitions now learnable, ``[1, L]``."""
        if batch.batch_dims != 2 or batch.batch_size[0] != self.n_envs:
            raise ValueError(f"expected a batch [n_envs={self.n_envs}, T], got {tuple(batch.batch_size)}")
        done, cut = self._flags(batch)
        uid = self._uids(done)
        ended, ended_cut = uid[done], cut[done]
        self._episode = self._episode.to(done.device) + done.sum(-1)
        rows = batch.numel()
        fresh = {k: v.reshape(rows, *v.shape[2:]) for k, v in batch.items(True, True)}
        flat_uid = uid.reshape(-1)
        if self.held:
            flat_uid = torch.cat([self._held_uid.to(flat_uid.device), flat_uid])
        release = torch.isin(flat_uid, ended[~ended_cut])
        discard = torch.isin(flat_uid, ended[ended_cut])
        keep_back = (~(release | discard)).nonzero().squeeze(-1)
        out = release.nonzero().squeeze(-1)
        # A stable sort by episode keeps each episode contiguous and in time order.
        out = out[torch.sort(flat_uid[out], stable=True).indices]
        # Plain tensors, one gather per key for each side: the TensorDict cat and three
        # indexings of every batch took most of the hold's time.
        held, released = {}, {}
        for key, value in fresh.items():
            if self.held:
                value = torch.cat([self._held[key], value])
            held[key], released[key] = value[keep_back], value[out].unsqueeze(0)
        self._held, self._held_uid = held, flat_uid[keep_back]
        self.batch_kept, self.batch_dropped = int((~ended_cut).sum()), int(ended_cut.sum())
        self.batch_released, self.batch_discarded = int(release.sum()), int(discard.sum())
        self.episodes_kept += self.batch_kept
        self.episodes_dropped += self.batch_dropped
        self.transitions_dropped += self.batch_discarded
        return _nested(released, torch.Size([1, out.numel()]), batch.device)

    def reset(self) -> None:
        """Forget held transitions (a new run, or envs reset from outside)."""
        self._held, self._held_uid = {}, torch.zeros(0, dtype=torch.int64)
        self._episode.zero_()



def _nested(leaves: dict[NestedKey, torch.Tensor], batch_size: torch.Size,
            device: torch.device | None) -> TensorDictBase:
    """A TensorDict of ``batch_size`` holding ``leaves`` under their (possibly nested) keys."""
    out = TensorDict(batch_size=batch_size, device=device)
    for key, value in leaves.items():
        out.set(key, value)
    return out
