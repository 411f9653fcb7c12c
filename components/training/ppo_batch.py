"""The PPO update's data path: values in one critic call, minibatches by index on few keys.

A collected batch carries some 30 keys (the env's state and reports, root and ``"next"``).
Indexing all of them for every minibatch was the largest cost of the update after the
networks themselves. The update keeps only the keys the loss reads (``loss_keys``), and
computes the values GAE needs without TorchRL's default two critic passes over root and
``"next"`` (``write_values``).
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.objectives import ClipPPOLoss


def loss_keys(loss: ClipPPOLoss) -> list[NestedKey]:
    """The root keys a ``ClipPPOLoss`` minibatch needs: the actor's and critic's inputs (any
    observation keys, an action mask...), the action, its log-prob, advantage, value target."""
    keys = loss.tensor_keys
    wanted = [*loss.actor_network.in_keys, *loss.critic_network.in_keys, keys.action, keys.sample_log_prob,
              keys.advantage, keys.value_target]
    return list(dict.fromkeys(k for k in wanted if not (isinstance(k, tuple) and k[0] == "next")))


def gae_keys(critic: TensorDictModuleBase, loss: ClipPPOLoss) -> list[NestedKey]:
    """What ``write_values`` and GAE read of a batch: observations (root and next), the
    action and its log-prob, next reward, done, terminated, truncated."""
    keys = loss.tensor_keys
    obs = list(critic.in_keys) + list(loss.actor_network.in_keys)
    nxt = [("next", k) if isinstance(k, str) else ("next", *k) for k in critic.in_keys]
    sig = [("next", keys.reward), ("next", keys.done), ("next", keys.terminated), ("next", "truncated")]
    return list(dict.fromkeys([*obs, keys.action, keys.sample_log_prob, *nxt, *sig]))


@torch.no_grad()
def write_values(batch: TensorDictBase, critic: TensorDictModuleBase, value_key: NestedKey = "state_value",
                 done_key: NestedKey = "done") -> TensorDictBase:
    """Write ``value_key`` and ``("next", value_key)`` into a time-contiguous ``[..., T]`` batch.

    One critic call over every root observation; the next value of step ``t`` is the value
    of step ``t + 1``, except after the last step and after a ``done`` (there the next
    observation is the episode's final one, not the following reset): those rows get a
    second critic call of their own. Equal to the critic applied to root and ``"next"``
    (what TorchRL's ``GAE`` does with a value network), at about half the rows.
    """
    shape = batch.batch_size
    in_keys = list(critic.in_keys)
    root = batch.select(*in_keys).reshape(-1)
    value = critic(root).get(value_key).reshape(*shape, -1)
    fresh = batch.get(("next", done_key)).reshape(shape).clone()
    fresh[..., -1] = True
    nxt = batch.get("next").select(*in_keys)[fresh]
    next_value = torch.empty_like(value)
    next_value[..., :-1, :] = value[..., 1:, :]
    next_value[fresh] = critic(nxt).get(value_key)
    batch.set(value_key, value)
    batch.set(("next", value_key), next_value)
    return batch


def minibatches(flat: TensorDictBase, size: int, epochs: int) -> Iterator[TensorDictBase]:
    """``epochs`` passes over ``flat`` ``[B]`` in minibatches of ``size`` rows, each pass in a
    new random order (``torch.randperm``, drawn at the start of the pass); the last rows of a
    pass that fill no whole minibatch are left out.

    Each pass gathers its rows once, one tensor per key, and hands out slices of it: a
    TensorDict index per minibatch (about 1 ms at 4096 rows, for every key) becomes one per
    pass, and the minibatches are views. The rows and their order are those of indexing
    ``flat[perm[start:start + size]]`` minibatch by minibatch.
    """
    rows = flat.numel()
    whole = rows - rows % size
    for _ in range(epochs):
        perm = torch.randperm(rows, device=flat.device)
        shuffled = flat[perm[:whole]]
        for start in range(0, whole, size):
            yield shuffled[start:start + size]
