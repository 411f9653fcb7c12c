"""Did a training learn anything? The signs that it did not, each in a few words.

A run can end without error and still have learned nothing: a budget too small for any
episode to finish (``train.frames=20000`` at 512 envs and 500 steps), ES holding every
transition because no episode ended within a batch, ``train.max_seconds=0``. Such a run
must say so instead of reporting success and offering its untouched policy as a model.
"""

from __future__ import annotations

import hashlib

from torch import nn


def weights_digest(module: nn.Module) -> str:
    """A hash of ``module``'s parameters and buffers (same weights, same digest)."""
    h = hashlib.sha256()
    for name, tensor in sorted(module.state_dict().items()):
        h.update(name.encode())
        h.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def learning_gaps(*, episodes: int, updates: int, elite: bool, initial_digest: str | None,
                  final_digest: str) -> list[str]:
    """Why a training learned nothing (empty: it learned).

    Args:
        episodes: finished training episodes.
        updates: iterations whose update received at least one transition.
        elite: the variant learns only from finished episodes (ES).
        initial_digest: :func:`weights_digest` of the network when the run started (None: unknown).
        final_digest: the same at the end.
    """
    gaps = []
    if episodes == 0:
        gaps.append("0 training episodes finished")
    if elite and updates == 0:
        gaps.append("ES kept no transition to learn from")
    if initial_digest is not None and initial_digest == final_digest:
        gaps.append("the weights are unchanged from the start")
    return gaps
