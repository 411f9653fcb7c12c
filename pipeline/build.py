"""Settings in, components out: the envs, transform stacks, trainers and planners a task runs.

Every task builds its parts here from its checked :class:`~pipeline.settings.load.Settings`;
below this module only plain, typed arguments exist.
"""

from __future__ import annotations

from collections.abc import Sequence

from torchrl.envs import EnvBase, TransformedEnv

from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from components.evaluation.runner import Policy
from components.training.elite_hold import EliteHold
from components.transforms.compose import find_transform, make_transforms
from components.transforms.elite_set import EliteSet
from pipeline.settings.env import EnvSettings, check_memory
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import Settings


def base_env(env: EnvSettings, maps: GridMap | Sequence[GridMap], *, n_envs: int | None = None,
             max_steps: int | None = None, seed: int = 0, map_sampling: str = "cycle") -> CleaningEnv:
    """A ``CleaningEnv`` over ``maps`` with the rules of ``env``.

    Args:
        env: the env settings (rules, rewards, start, device).
        maps: the map(s) the rows hold.
        n_envs, max_steps: instead of the settings' batch size and cap (evaluations use their own).
        seed: the env's seed.
        map_sampling: ``"cycle"`` or ``"random"`` (a map drawn at every reset).
    """
    rooms = [maps] if isinstance(maps, GridMap) else list(maps)
    n = env.n_envs if n_envs is None else n_envs
    check_memory(n, rooms)
    r = env.rewards
    try:
        return CleaningEnv(rooms, n, max_steps=env.max_steps if max_steps is None else max_steps, start=env.start,
                           map_sampling=map_sampling, block_corner_cutting=env.block_corner_cutting,
                           reward_dirty=r.dirty, reward_clean=r.clean, reward_obstacle=r.obstacle,
                           reward_per_turn=r.per_turn, device=env.device, seed=seed,
                           sensor_radius=env.sensor_radius, sensor_metric=env.sensor_metric)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"env: {err}") from err


def make_env(settings: Settings, maps: Sequence[GridMap], *, n_envs: int | None = None,
             max_steps: int | None = None, seed: int = 0) -> TransformedEnv:
    """The variant's transform stack over a ``CleaningEnv`` of ``maps`` (a random map each reset when several)."""
    base = base_env(settings.env, maps, n_envs=n_envs, max_steps=max_steps, seed=seed,
                    map_sampling="random" if len(maps) > 1 else "cycle")
    try:
        return TransformedEnv(base, make_transforms(settings.variant.make_transforms()))
    except (TypeError, ValueError) as err:  # a transform that refuses this env (its maps, its rules)
        raise ConfigError(f"variant={settings.variant.name}: {err}") from err


def make_trainer(settings: Settings, env: EnvBase):
    """The algorithm named by ``algo``, sized by ``env``'s observation."""
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    return settings.algo.trainer(obs_dim, env.action_spec, settings.algo.config, device=settings.device)


def elite_marker(settings: Settings, env: EnvBase) -> EliteHold | None:
    """ES when the variant learns only from finished episodes: an ``EliteHold`` over the env's rows."""
    if not settings.variant.elite:
        return None
    es = find_transform(env, EliteSet)
    if es is None:
        raise ConfigError(f"variant={settings.variant.name}: elite is true but the stack has no EliteSet transform")
    done_key, trunc_key, term_key, _ = es.in_keys
    return EliteHold(int(env.batch_size[0]), done_key=done_key, truncated_key=trunc_key, terminated_key=term_key)


def build_planners(settings: Settings, names: Sequence[str] | None = None,
                   checkpoint: str | None = None) -> dict[str, Policy]:
    """Fresh planners by name (default: ``eval.planners``); ``checkpoint`` stands in for ``eval.checkpoint``."""
    return settings.planners.build(settings.eval.planners if names is None else names, checkpoint=checkpoint)


def check_planners_fit(planners: dict[str, Policy], env: EnvBase, key: str) -> None:
    """Refuse, in one line, a learned policy whose input does not fit ``env`` (before any episode).

    A policy trained with the full map cannot read a range sensor's known map, nor one trained with
    a sensor the full map: its observation width differs (``PolicyPlanner.fits``).
    """
    misfits = [name for name, p in planners.items() if hasattr(p, "fits") and not p.fits(env)]
    if misfits:
        sensor = getattr(env, "sensor_radius", None)
        now = "the full map (env.sensor.radius=full)" if sensor is None else f"a range sensor (env.sensor.radius={sensor})"
        raise ConfigError(f"{key}: {', '.join(repr(n) for n in misfits)} cannot read this env's observation: the env "
                          f"gives {now}, and the policy was trained on the other; expected env.sensor as in its model "
                          "card (components/policies/MODEL_CARD.md: cleaner reads the full map, cleaner_online "
                          "a range sensor of any radius), or leave it out")
