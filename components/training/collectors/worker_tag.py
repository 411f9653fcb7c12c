"""``WorkerTag``: which collector worker's env a transition came from."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

#: The key every transition of a tagged env carries: its worker's index.
WORKER_KEY = "worker"


class WorkerTag(Transform):
    """Writes the constant ``worker`` index into every reset and step of a batched env.

    An asynchronous collector hands over one worker's batch at a time; the training loop
    keeps per-env state across batches (the ES hold, the episode returns), so it needs to
    know whose env rows a batch holds. The tag rides in the data, so it is right whatever
    the backend (processes or Ray actors) and whatever order the batches arrive in.

    Observation: adds ``worker`` int64 ``[*batch]`` (the same value everywhere). Action,
    reward and termination are unchanged.

    Args:
        worker: this env's worker index (``>= 0``).
        out_keys: the one key written (default ``["worker"]``).
    """

    def __init__(self, worker: int, *, out_keys: list[str] | None = None) -> None:
        if isinstance(worker, bool) or not isinstance(worker, int) or worker < 0:
            raise ValueError(f"worker: expected an integer >= 0, got {worker!r}")
        out_keys = list(out_keys) if out_keys is not None else [WORKER_KEY]
        if len(out_keys) != 1:
            raise ValueError(f"out_keys: expected one key, got {out_keys}")
        super().__init__(in_keys=[], out_keys=out_keys)
        self.worker = worker

    def _tag(self, tensordict: TensorDictBase) -> TensorDictBase:
        shape = self.parent.batch_size if self.parent is not None else tensordict.batch_size
        return tensordict.set(self.out_keys[0], torch.full(shape, self.worker, dtype=torch.int64,
                                                           device=tensordict.device))

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._tag(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._tag(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Unbounded(shape=observation_spec.shape, dtype=torch.int64,
                                                       device=observation_spec.device)
        return observation_spec
