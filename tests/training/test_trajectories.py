"""What a fixed seed reproduces: exact data pinned for any machine, the learning compared within tolerance.

Issue 19 pinned digests of a short training run (collected batches, learned batches, final
weights); issue 29 found them failing on another machine, already at the first collected
batch. The cause is torch's float kernels, not the env (docs/reliability.md, "What is
reproducible"): ATen picks its CPU kernels by instruction set at run time (weight
initialisation's ``uniform_``, ``log_softmax``, ``exp``, ``pow``) and MKL picks its matrix
product kernels by CPU, so network outputs and log-probabilities differ in their last bits
from one CPU to another. Maps, starts, observations, rewards and every env transition are
bit-identical under every emulated machine (``ATEN_CPU_CAPABILITY=default``,
``MKL_CBWR=COMPATIBLE``, ``NUMBA_CPU_NAME=generic``, 1 or 2 threads).

So this module pins with recorded digests only what is exact on every machine:

- the maps: the generated training banks of both recipes and the evaluation suites;
- the random starts of the default recipe's env;
- env transitions (the transformed env, ``make_env``) for a fixed action schedule;
- collection under a fixed integer policy through ``train_loop`` (the Collector, the ES
  hold, the batches an update receives);

and checks the float side without one machine's bits: a short training run of each recipe
(the parts of ``pipeline.train.session.run_session``, MLflow aside) has its first batch's mean log-prob and
its final weight norms within tolerance of the recorded ones (float noise moves them by
~1e-9; another seed by 1e-2), and repeats bit for bit within one process.

Same data before and after a change (a speed-up must not alter one bit of what is learned),
on one machine: ``python benchmarks/reliability/same_data.py --base <commit>`` runs a short
training of each recipe for the working tree and for ``<commit>`` and prints, per recipe,
whether the collected batches, learned batches, losses, greedy checks, final weights and
optimiser state are bit-identical.
``python -m tests.training.test_trajectories`` prints today's values to record.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

import components  # noqa: F401  (before torch: the OpenMP wait policy, when run as a script)
import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from components.env.maps.suites import suite_rooms
from components.training.loop import LoopConfig, train_loop
from pipeline.build import elite_marker, make_env, make_trainer
from pipeline.settings.load import load_settings

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
#: What each hashed batch holds: the update's inputs (the ES hold's input and output).
KEYS = ("observation", "action", "action_log_prob", ("next", "observation"), ("next", "reward"),
        ("next", "done"), ("next", "terminated"))
#: The same without the policy's float output: what a fixed integer policy makes exact.
EXACT_KEYS = ("observation", "action", "position", "heading", ("next", "observation"), ("next", "reward"),
              ("next", "env_reward"), ("next", "done"), ("next", "terminated"), ("next", "truncated"))
#: A 100-step cap: truncations (ES drops) and terminations both happen within the 10 batches.
COMMON = ["env.max_steps=100", "train.progress=false"]
RECIPES = {
    "default": [],  # variant=all on 256 generated furnished 5x5 rooms, random starts, DNUT step
    "paper_literal": ["+experiment=paper_literal"],  # empty5x5, fixed start, DNUT raw offset
}
ITERATIONS = 10
SUITES = ("smoke", "dev", "test", "styles")


def _digest(tensors: Iterable[torch.Tensor]) -> str:
    digest = hashlib.sha256()
    for t in tensors:
        digest.update(t.detach().contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def _batch_digest(batch: TensorDictBase, keys=KEYS) -> str:
    return f"{batch.numel()}:" + _digest(batch.get(key) for key in keys)


def _config(recipe: str):
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose("config", overrides=[*COMMON, *RECIPES[recipe]])


def _maps_digest(maps) -> str:
    return f"{len(maps)}:" + _digest(t for m in maps for t in (torch.tensor(m.obstacles),
                                                              torch.tensor([*m.start, m.heading])))


class _Tap:
    """``target`` with every batch its ``method`` receives hashed into ``digests`` first."""

    def __init__(self, target, method: str, keys=KEYS) -> None:
        self._target, self._method, self._keys = target, method, keys
        self.digests: list[str] = []
        self.first: TensorDictBase | None = None

    def __getattr__(self, name: str):
        attr = getattr(self._target, name)
        if name != self._method:
            return attr

        def tapped(batch, *args, **kwargs):
            if self.first is None:
                self.first = batch.clone()
            self.digests.append(_batch_digest(batch, self._keys))
            return attr(batch, *args, **kwargs)
        return tapped

    def __call__(self, batch, *args, **kwargs):  # the ES hold is called
        return self.__getattr__("__call__")(batch, *args, **kwargs)


class TilePolicy(TensorDictModuleBase):
    """A fixed integer policy: the best tile reward among the 8 moves, ties broken by a hash.

    Reads the observation's first 8 entries (TL's tile rewards in action order: 0, -1 or -2,
    exact small integers), ``"position"``, ``"step_count"`` and the row number; writes ``"action"`` and a
    zero ``"action_log_prob"``. Integer arithmetic only, so its actions are the same on any
    machine given the same observations; it cleans most rooms within the 100-step cap.
    """

    def __init__(self) -> None:
        super().__init__()
        self.in_keys = ["observation", "position", "step_count"]
        self.out_keys = ["action", "action_log_prob"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tile = tensordict.get("observation")[..., :8].round().long()
        pos, step = tensordict.get("position"), tensordict.get("step_count")
        row = torch.arange(pos.shape[0]).unsqueeze(-1)  # rows that start alike go apart
        noise = (pos[..., :1] * 7 + pos[..., 1:] * 11 + step * 5 + row * 13 + torch.arange(8) * 3) % 16
        # (3 * a) % 16 differs for every action a: no ties
        action = (tile * 16 + noise).argmax(-1)
        tensordict.set("action", action)
        tensordict.set("action_log_prob", torch.zeros(action.shape))
        return tensordict


class FixedTrainer:
    """What ``train_loop`` needs of a trainer, around :class:`TilePolicy`; learns nothing."""

    algo = "fixed"

    def __init__(self, frames_per_batch: int) -> None:
        self.frames_per_batch = frames_per_batch
        self.collect_policy = self.policy = TilePolicy()

    def step_schedules(self, frames: int) -> None:
        pass

    def update(self, batch: TensorDictBase, keep: torch.Tensor | None = None) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict, weights_only: bool = False) -> None:
        pass

    def policy_spec(self) -> dict:
        return {"kind": "fixed"}


def _builders(cfg):
    """``(settings, maps, make_env, make_trainer, elite_marker)`` of a composed config."""
    settings = load_settings(cfg)
    return settings, settings.maps, make_env, make_trainer, elite_marker


def exact_fingerprint(recipe: str) -> dict:
    """Digests of what is exact on any machine: maps, starts, fixed-action steps, fixed-policy collection."""
    cfg = _config(recipe)
    settings, maps, make_env, _, elite_marker = _builders(cfg)
    env = make_env(settings, maps, n_envs=64, seed=int(cfg.seed))
    starts = [env.reset() for _ in range(3)]
    td = env.reset()
    steps = []
    rows = torch.arange(64)
    for t in range(150):  # past the 100-step cap: truncations and the resets after them
        td["action"] = (t * 5 + rows * 3 + (t * rows) % 7) % 8
        out, td = env.step_and_maybe_reset(td)
        steps.append(out.get("next").select(*(k[1] for k in EXACT_KEYS if isinstance(k, tuple)), "position",
                                            "heading", "grid", "stacked_value"))
    env = make_env(settings, maps, seed=int(cfg.seed))
    trainer = _Tap(FixedTrainer(int(cfg.algo.config.frames_per_batch)), "update", EXACT_KEYS)
    elite = _Tap(elite_marker(settings, env), "__call__", EXACT_KEYS)
    state = train_loop(env, trainer, LoopConfig(frames=4 * trainer.frames_per_batch, eval_every=0, progress=False),
                       elite=elite)
    return {"maps": _maps_digest(maps),
            "starts": _digest(s.get(k) for s in starts for k in ("position", "heading", "map_id")),
            "steps": _digest(t for s in steps for t in s.values(True, True)),
            "collected": elite.digests, "learned": trainer.digests, "episodes": state.episodes}


def fingerprint(recipe: str) -> dict:
    """A short training run's digests (collected batches, updates' batches, final weights) and floats."""
    cfg = _config(recipe)
    settings, maps, make_env, make_trainer, elite_marker = _builders(cfg)
    torch.manual_seed(int(cfg.seed))
    env = make_env(settings, maps, seed=int(cfg.seed))
    eval_env = make_env(settings, maps, n_envs=1 if len(maps) == 1 else 32, seed=int(cfg.seed) + 1)
    trainer = _Tap(make_trainer(settings, env), "update")
    elite = _Tap(elite_marker(settings, env), "__call__")
    frames = ITERATIONS * int(trainer.frames_per_batch)
    state = train_loop(env, trainer, LoopConfig(frames=frames, eval_every=2, progress=False),
                       eval_env=eval_env, elite=elite)
    weights = trainer.network.state_dict()
    return {"collected": elite.digests, "learned": trainer.digests, "episodes": state.episodes,
            "weights": _digest(weights.values()),
            "first_log_prob": float(elite.first.get("action_log_prob").double().mean()),
            "weight_norms": {k: float(v.double().norm()) for k, v in weights.items()}}


#: Recorded on 2026-12-20 (commit 331835e); equal under ATEN_CPU_CAPABILITY=default,
#: NUMBA_CPU_NAME=generic, MKL_CBWR=COMPATIBLE and 1 or 2 threads.
EXACT = {
    "default": {
        "maps": "256:7ab6ea14f35d947c", "starts": "ef66da3764075e38", "steps": "a99ace99aad327fc",
        "collected": ["8192:c4d94cef4ddd8758", "8192:95195f1f67a22dda", "8192:5365428a268185dd",
                      "8192:b05a899fd7047df6"],
        "learned": ["6339:de1b2780b6e847eb", "6043:f38bade759909974", "5822:662539f4c475eaf2"],
        "episodes": 587},
    "paper_literal": {
        "maps": "1:78877fa898f0b4c4", "starts": "fd9243e1ba57263e", "steps": "a4c96b8a289fcbf8",
        "collected": ["8192:a10017d3b6dc37c0", "8192:8fe24e2a21cce8d7", "8192:b5b5826d47582584",
                      "8192:ae6e87caad1d6fe7"],
        "learned": ["4704:b3626eb58d95c916", "9632:a3fdef292956568b", "9984:e0708a503959c1a5"],
        "episodes": 672},
}
#: The float side of the same run, compared within tolerance (recorded with EXACT).
TRAINED = {
    "default": {"first_log_prob": -2.075838217875571, "weight_norms": {
        "net.0.weight": 4.7324556, "net.0.bias": 1.1729678, "net.2.weight": 4.6409496, "net.2.bias": 0.5409239,
        "net.4.weight": 1.6544788, "net.4.bias": 0.1896874}},
    "paper_literal": {"first_log_prob": -2.070213357830653, "weight_norms": {
        "net.0.weight": 4.7032277, "net.0.bias": 1.1599229, "net.2.weight": 4.6251265, "net.2.bias": 0.5922284,
        "net.4.weight": 1.6366415, "net.4.bias": 0.2180339}},
}
SUITE_DIGESTS = {"smoke": "5:80fba61d3494cae3", "dev": "40:4bbc0a923e2ae41c", "test": "108:62808caa7e93a6f0",
                 "styles": "7:d1e906969afb2c88"}
#: Float noise across CPUs moved the first batch's mean log-prob by ~2e-9 and the weight norms
#: by < 1e-7 (relative); one flipped sample moves the mean by ~1e-6; another seed moves the
#: norms by 0.7%..12% (every tensor by more than WEIGHT_REL).
LOG_PROB_ABS = 1e-5
WEIGHT_REL = 5e-3


@pytest.fixture(scope="module")
def trained() -> dict[str, dict]:
    return {}


def _trained(cache: dict, recipe: str) -> dict:
    if recipe not in cache:
        cache[recipe] = fingerprint(recipe)
    return cache[recipe]


@pytest.mark.parametrize("suite", SUITES)
def test_trajectories__suite_rooms_match_recorded(suite):
    assert _maps_digest(suite_rooms(suite)) == SUITE_DIGESTS[suite]


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_trajectories__maps_starts_steps_and_fixed_policy_match_recorded(recipe):
    assert exact_fingerprint(recipe) == EXACT[recipe]


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_trajectories__training_matches_recorded_within_tolerance(recipe, trained):
    got, want = _trained(trained, recipe), TRAINED[recipe]
    assert got["first_log_prob"] == pytest.approx(want["first_log_prob"], abs=LOG_PROB_ABS)
    assert got["weight_norms"] == pytest.approx(want["weight_norms"], rel=WEIGHT_REL)


def test_trajectories__training_repeats_bit_for_bit(trained):
    assert fingerprint("default") == _trained(trained, "default")


if __name__ == "__main__":  # prints the values to record
    print("SUITE_DIGESTS =", {s: _maps_digest(suite_rooms(s)) for s in SUITES})
    for name in sorted(RECIPES):
        print("EXACT", name, exact_fingerprint(name))
        got = fingerprint(name)
        print("TRAINED", name, {k: got[k] for k in ("first_log_prob", "weight_norms")})
