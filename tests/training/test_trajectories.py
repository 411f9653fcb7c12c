"""Issue 19, point 3: faster collection must not change what is learned.

A short training run of the default recipe (and of the paper's literal reading, the recipe
``benchmarks/training/vs_peers.py`` times) on a fixed seed goes through the same parts as
``pipeline.train.train`` (``make_env``, ``make_trainer``, ``elite_marker``, ``train_loop``
with greedy checks), MLflow aside. Every batch the update receives and the final weights are
hashed; the digests were recorded on the code before the collection changes of issue 19
(commit 77e1928). Any change to the env, its transforms, the policy's forward, the
collector settings or the loss that alters one bit of a trajectory fails here.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from components.training.loop import LoopConfig, train_loop
from pipeline.build import elite_marker, make_env, make_trainer
from pipeline.settings.load import load_settings

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
#: What each hashed batch holds: the update's inputs (the ES hold's input and output).
KEYS = ("observation", "action", "action_log_prob", ("next", "observation"), ("next", "reward"),
        ("next", "done"), ("next", "terminated"))
#: A 100-step cap: truncations (ES drops) and terminations both happen within the 10 batches.
COMMON = ["env.max_steps=100", "train.progress=false"]
RECIPES = {
    "default": [],  # variant=all on 256 generated furnished 5x5 rooms, random starts, DNUT step
    "paper_literal": ["+experiment=paper_literal"],  # empty5x5, fixed start, DNUT raw offset
}
ITERATIONS = 10


def _batch_digest(batch) -> str:
    return f"{batch.numel()}:" + _digest(batch.get(key) for key in KEYS)


class _Tap:
    """``target`` with every batch its ``method`` receives hashed into ``digests`` first."""

    def __init__(self, target, method: str) -> None:
        self._target, self._method = target, method
        self.digests: list[str] = []

    def __getattr__(self, name: str):
        attr = getattr(self._target, name)
        if name != self._method:
            return attr

        def tapped(batch, *args, **kwargs):
            self.digests.append(_batch_digest(batch))
            return attr(batch, *args, **kwargs)
        return tapped

    def __call__(self, batch, *args, **kwargs):  # the ES hold is called
        return self.__getattr__("__call__")(batch, *args, **kwargs)


def _digest(tensors) -> str:
    digest = hashlib.sha256()
    for t in tensors:
        digest.update(t.detach().contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def fingerprint(recipe: str) -> dict:
    """Digests of the first ``ITERATIONS`` collected batches (the ES hold's input), of the batches
    the updates received (its output) and of the final weights."""
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=[*COMMON, *RECIPES[recipe]])
    settings = load_settings(cfg)
    torch.manual_seed(int(cfg.seed))
    maps = settings.maps
    env = make_env(settings, maps, seed=int(cfg.seed))
    eval_env = make_env(settings, maps, n_envs=1 if len(maps) == 1 else 32, seed=int(cfg.seed) + 1)
    trainer = _Tap(make_trainer(settings, env), "update")
    elite = _Tap(elite_marker(settings, env), "__call__")
    frames = ITERATIONS * int(trainer.frames_per_batch)
    state = train_loop(env, trainer, LoopConfig(frames=frames, eval_every=2, progress=False),
                       eval_env=eval_env, elite=elite)
    return {"collected": elite.digests, "learned": trainer.digests, "episodes": state.episodes,
            "weights": _digest(trainer.network.state_dict().values())}


#: Recorded on commit 77e1928 (before issue 19's collection changes); 1 and 2 torch threads alike.
RECORDED = {
    "default": {
        "collected": ["8192:54f8e8f4d3ea6ed6", "8192:315279fdc1aa49c5", "8192:b2f626531051e969",
                      "8192:c94f8d5ee092e545", "8192:f677723e53b65fe2", "8192:ad1210ca19caf268",
                      "8192:30da325442fca150", "8192:9f3a54e99e916ec4", "8192:42de1439fa407557",
                      "8192:604274e831f79e5e"],
        "learned": ["122:2985173e7dc1310d", "453:11593d94f739404a", "1881:1d060140845ef706",
                    "492:f1af5daa1e4defe5"],
        "episodes": 513, "weights": "2787d22c912cf002"},
    "paper_literal": {
        "collected": ["8192:b6365bfa95449f93", "8192:705b0edfa907d173", "8192:6e5b43abfd0b2333",
                      "8192:1698aed5a4e40b8e", "8192:4bad7e2839faf187", "8192:2bc9117e7c54e826",
                      "8192:6f8864a0a7e44c91", "8192:e9ea3cc717336a2b", "8192:0db964c8f7f96509",
                      "8192:ec60a1347c66e5ab"],
        "learned": ["211:cc0f4a1c39da6409", "990:c46cb062f79ad94e", "393:38e0d751b8e0126c",
                    "111:60d5809f64e68adb"],
        "episodes": 514, "weights": "de2b764ee6bd808b"},
}


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_trajectories__fixed_seed_matches_recorded(recipe):
    assert fingerprint(recipe) == RECORDED[recipe]


if __name__ == "__main__":  # prints the fingerprints to record
    for name in sorted(RECIPES):
        print(name, fingerprint(name))
