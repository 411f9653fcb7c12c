"""The five variants: one word each, from Python and from the Hydra configs."""

from __future__ import annotations

from pathlib import Path

import hydra.utils
import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.transforms import (
    VARIANTS,
    EliteSet,
    LocalTileRewards,
    NearestDirty,
    StackedValueShaping,
    find_transform,
    make_transforms,
)

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf" / "variant"
SIZES_5X5 = {"all": 18, "original": 75, "no_dnut": 16, "no_rs": 18, "no_es": 18}
EMPTY_5X5 = (".....",) * 5


def _variant_cfg(name: str):
    # The sections a variant reads by interpolation, as the root config (pipeline/conf/config.yaml) has them.
    top = OmegaConf.load(CONF.parent / "config.yaml")
    root = OmegaConf.create({"shaping": top.shaping, "dnut": top.dnut, "variant": OmegaConf.load(CONF / f"{name}.yaml")})
    OmegaConf.resolve(root)
    return root.variant


@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("name", list(VARIANTS))
def test_compose__every_variant_passes_check_env_specs(drawn_map, name, n):
    env = TransformedEnv(CleaningEnv(drawn_map(*EMPTY_5X5), n), make_transforms(name))
    check_env_specs(env)
    td = env.reset()
    assert td["observation"].shape == (n, SIZES_5X5[name]) and td["observation"].dtype == torch.float32


@pytest.mark.parametrize("name", list(VARIANTS))
def test_compose__hydra_variant_configs_build_the_same_stacks(drawn_map, name):
    cfg = _variant_cfg(name)
    assert cfg.name == name
    assert cfg.elite == VARIANTS[name].elite
    transforms = hydra.utils.instantiate(cfg.transforms)
    env = TransformedEnv(CleaningEnv(drawn_map("....#", "..#..", "....."), 4), make_transforms(transforms))
    check_env_specs(env)
    reference = TransformedEnv(CleaningEnv(drawn_map("....#", "..#..", "....."), 4), make_transforms(name))
    assert [type(t) for t in env.transform] == [type(t) for t in reference.transform]
    assert (find_transform(env, EliteSet) is not None) == cfg.elite


def test_compose__all_has_tl_dnut_rs_es_and_a_policy_key(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map(*EMPTY_5X5), 2), make_transforms("all"))
    for cls in (LocalTileRewards, NearestDirty, StackedValueShaping, EliteSet):
        assert find_transform(env, cls) is not None
    td = env.reset()
    assert "local_rewards" not in td.keys() and "nearest_dirty" not in td.keys()
    kept = TransformedEnv(CleaningEnv(drawn_map(*EMPTY_5X5), 2), make_transforms("all", keep_parts=True)).reset()
    assert torch.equal(kept["observation"], torch.cat((kept["local_rewards"], kept["heading_onehot"],
                                                       kept["nearest_dirty"]), -1))


def test_compose__options_reach_the_transforms(drawn_map):
    stack = make_transforms("all", dnut_metric="euclidean", dnut_encoding="bounded", shaping_base=2.0, window=5)
    env = TransformedEnv(CleaningEnv(drawn_map(*EMPTY_5X5), 1), stack)
    assert env.reset()["observation"].shape == (1, 24 + 8 + 3)
    assert find_transform(env, StackedValueShaping).base == 2.0


def test_compose__bad_variants_raise():
    with pytest.raises(ValueError, match="expected one of"):
        make_transforms("everything")
    with pytest.raises(ValueError, match="expected at least one observation transform"):
        make_transforms([StackedValueShaping()])
    with pytest.raises(TypeError, match="expected TorchRL Transform"):
        make_transforms([object()])


def _rollout(gmap, env_backend: str, backend: str, device: str = "cpu"):
    env = TransformedEnv(CleaningEnv(gmap, 8, max_steps=40, start="random", seed=1, backend=env_backend,
                                     device=device), make_transforms("all", backend=backend))
    torch.manual_seed(0)
    return env.rollout(60, break_when_any_done=False).to("cpu")


def test_compose__torch_path_matches_numba_path(drawn_map):
    gmap = drawn_map("....#.", ".#....", "...#..", "#.....")
    numba_run, torch_run = _rollout(gmap, "numba", "numba"), _rollout(gmap, "torch", "torch")
    for key in ("observation", ("next", "observation"), ("next", "reward"), ("next", "env_reward")):
        assert torch.equal(numba_run[key], torch_run[key])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_compose__cuda_matches_cpu(drawn_map):
    gmap = drawn_map("....#.", ".#....", "...#..", "#.....")
    cpu_run, cuda_run = _rollout(gmap, "numba", "auto"), _rollout(gmap, "auto", "auto", "cuda")
    for key in (("next", "observation"), ("next", "reward")):
        assert torch.equal(cpu_run[key], cuda_run[key])


def test_compose__benchmark_env_is_the_observation_stack(drawn_map):
    from components.transforms.compose import benchmark_env

    env = benchmark_env(drawn_map(*EMPTY_5X5), 4)
    assert [type(t).__name__ for t in env.transform] == ["LocalTileRewards", "NearestDirty", "CatTensors"]
    full = benchmark_env(drawn_map(*EMPTY_5X5), 4, observation_only=False)
    assert find_transform(full, EliteSet) is not None and find_transform(full, StackedValueShaping) is not None
    assert env.reset()["observation"].shape == (4, 18)
