"""Zero-shot evaluation of a freshly trained policy beside the classical planners.

The policy runs on each of ``train.eval_maps`` where its input fits: an observation bound to
one map size (``variant=original``'s full grid, ``3*H*W`` values) cannot be fed another
room, so such a map is skipped, one line says so, and the policy is evaluated on its
training map instead.

Tracked (when a training run is given): the first evaluated map's numbers as
``zeroshot/*`` on the training run (tag ``zeroshot_map``); further maps as child runs
(tag ``kind=zeroshot``); the baselines (``train.eval_planners``) as evaluation runs of
``tracking.eval_experiment`` that the training run links to (tags ``baseline.<map>.<planner>``
and its description), logged once however many training runs use them.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.viewer import render_episode_gif
from components.evaluation.reports.report import write_pictures
from components.tracking.evaluation_runs import log_run
from components.tracking.mlflow_run import TrackedRun
from components.tracking.schema import ZEROSHOT_PREFIX, planner_metrics
from components.tracking.store import run_url
from pipeline.build import base_env, make_env
from pipeline.evaluate.room import evaluate_map
from pipeline.runs.tracking import log_room
from pipeline.settings.env import GENERATED
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import Settings
from pipeline.settings.params import evaluate_params
from pipeline.settings.train import POLICY

log = logging.getLogger(__name__)


@dataclass
class ZeroShot:
    """The evaluated maps' documents, the line saying what was skipped, the baseline links."""

    documents: list[dict[str, Any]] = field(default_factory=list)
    skipped: str | None = None
    links: dict[str, str] = field(default_factory=dict)


def evaluate_trained(settings: Settings, checkpoint: Path, out_dir: Path, tracker: TrackedRun | None = None,
                     obs_dim: int | None = None, frames: int | None = None) -> ZeroShot:
    """Evaluate the checkpoint's policy and ``train.eval_planners`` on each map where the policy fits.

    Writes ``<out_dir>/<map>/path_<planner>.png`` and the policy's ``episode_policy.gif``.

    Args:
        settings: the run's settings.
        checkpoint: the policy's checkpoint.
        out_dir: the run folder.
        tracker: the training run to log to (``None``: nothing is logged).
        obs_dim: the policy's input width (``None``: every map is assumed to fit).
        frames: the training run's final frame count (the step of ``zeroshot/*``).
    """
    t = settings.train
    maps, skipped = runnable_maps(settings, obs_dim)
    result = ZeroShot(skipped=skipped)
    if skipped:
        print(skipped)
        if tracker is not None:
            tracker.set_tags({"zeroshot_skipped": skipped})
    env = settings.env.with_start(t.eval_start)  # each room's own start (Table I), whatever training drew
    for i, (name, gmap) in enumerate(maps):
        planners = settings.planners.build([*t.eval_policies, *t.eval_planners], checkpoint=str(checkpoint))
        planners, misfits = _acting(planners, settings, gmap)
        if misfits:
            line = (f"zero-shot on {name}: skipped {', '.join(misfits)}: a policy whose input does not fit this env "
                    f"(trained with another env.sensor)")
            log.info(line)
            result.skipped = line if result.skipped is None else f"{result.skipped}; {line}"
        started = int(time.time() * 1000)  # the room's runs last as long as its evaluation did
        doc = evaluate_map(gmap, planners, env=env, episodes=t.eval_episodes,
                           max_steps=episode_cap(settings.eval, settings.env, gmap, env_override=False),
                           seed=settings.seed, label=room_label(name, gmap), time_model=settings.eval.time)
        folder = out_dir / Path(name).stem
        _pictures(settings, gmap, doc, folder)
        if tracker is not None:
            _track(settings, tracker, gmap, doc, folder, i == 0, frames, result, started)
        result.documents.append(doc)
    return result


def _acting(planners: dict[str, Any], settings: Settings, gmap: GridMap) -> tuple[dict[str, Any], list[str]]:
    """``planners`` less the policies that cannot read this env's observation, and their names."""
    env = base_env(settings.env, [gmap], n_envs=1)
    misfits = [n for n, p in planners.items() if hasattr(p, "fits") and not p.fits(env)]
    return {n: p for n, p in planners.items() if n not in misfits}, misfits


def room_label(spec: str, gmap: GridMap) -> str:
    """How the results and the tag ``zeroshot_map`` name a room: a built-in by its name, a map file by the
    room's own name (a study's suite rooms are written to temporary files: their path names nothing)."""
    return gmap.name if Path(spec).is_file() else spec


def observation_size(settings: Settings, gmap: GridMap) -> int:
    """Width of the variant's ``"observation"`` on ``gmap``."""
    env = make_env(settings, [gmap], n_envs=1)
    return int(env.observation_spec["observation"].shape[-1])


def runnable_maps(settings: Settings, obs_dim: int | None) -> tuple[list[tuple[str, GridMap]], str | None]:
    """``train.eval_maps`` where an input of ``obs_dim`` values fits, and the line about the others."""
    maps = [(n, load_map(n)) for n in settings.train.eval_maps]
    if obs_dim is None:
        return maps, None
    sizes = {name: observation_size(settings, gmap) for name, gmap in maps}
    fits = [(n, g) for n, g in maps if sizes[n] == obs_dim]
    misfits = [n for n, _ in maps if sizes[n] != obs_dim]
    if not misfits:
        return fits, None
    train_map = settings.env.map
    instead = "nothing instead (it trained on generated rooms)"
    if train_map != GENERATED and train_map not in [n for n, _ in fits]:
        fits.append((train_map, load_map(train_map)))
        instead = f"its training map {train_map} instead"
    skipped = ", ".join(f"{n} ({sizes[n]} inputs)" for n in misfits)
    line = (f"zero-shot: skipped {skipped}: variant={settings.variant.name}'s input is bound to its training map's "
            f"size and the policy takes {obs_dim} values; evaluated on {instead}")
    return fits, line


def _pictures(settings: Settings, gmap: GridMap, doc: dict[str, Any], folder: Path) -> None:
    if not settings.eval.pictures:
        return
    write_pictures(gmap, doc, folder)
    policy = next(p for p in doc["planners"] if p["planner"] == POLICY)
    render_episode_gif(gmap, [tuple(s) for s in policy["path"]], folder / "episode_policy.gif")


def _track(settings: Settings, tracker: TrackedRun, gmap: GridMap, doc: dict[str, Any], folder: Path,
           first: bool, frames: int | None, result: ZeroShot, started: int) -> None:
    episodes = settings.train.eval_episodes
    cap = episode_cap(settings.eval, settings.env, gmap, env_override=False)
    baselines = list(settings.train.eval_planners)
    stem = Path(doc["map"]).stem
    if baselines:
        runs = log_room(settings, gmap, doc, planners=baselines, episodes=episodes, max_steps=cap,
                        params={**evaluate_params(settings, cap), "eval.episodes": episodes, "env.map": doc["map"]},
                        folder=folder, kind="baselines", start_time=started)
        for planner, run_id in runs.planners.items():
            result.links[f"{planner} on {doc['map']}"] = run_url(runs.experiment_id, run_id)
            tracker.set_tags({f"baseline.{stem}.{planner}": run_id})
    metrics = planner_metrics(doc, POLICY, ZEROSHOT_PREFIX)
    if first:
        tracker.log_summary(metrics, step=frames)
        tracker.set_tags({"zeroshot_map": doc["map"]})
        return
    files = [(folder / f, None) for f in ("path_policy.png", "episode_policy.gif")]
    log_run(tracker.client, tracker.experiment_id, f"{tracker.run_name}-{stem}",
            {"kind": "zeroshot", "map": doc["map"], "planner": POLICY, "task": "train"},
            {"eval.episodes": episodes, "eval.max_steps": cap}, metrics, files, parent=tracker.run_id,
            start_time=started)
