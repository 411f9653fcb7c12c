"""Same-machine before/after check of what training collects and learns: one JSON line per recipe.

A speed change must leave the data alone. ``tests/training/test_trajectories.py`` pins
digests recorded on one machine; floats differ between machines, so a change is checked on
the machine where it is made: this script runs a short training of each recipe (``RECIPES``)
through the main job's parts (``make_env``, ``make_trainer``, ``elite_marker``,
``train_loop`` with greedy checks, no MLflow) and prints the digests of every collected
batch (all its keys, as the loop receives it from the collector), every batch the update received, every update's losses (the exact floats), the
greedy checks' results and the final weights and optimiser state. Run it on two trees in
turn and compare the lines (``--compare``): equal lines, equal data.

The recipes: ``default`` (variant=all on generated furnished 5x5 rooms, DNUT ``step``),
``paper_literal`` (the stack ``vs_peers`` times) and ``cleaner`` (the learned cleaner's
``MoveScorer`` over a masked categorical, no ES, its KL anchor on; few small envs).

Usage, the tree at ``COMMIT`` against this one::

    git archive COMMIT | tar -x -C /tmp/base
    (cd /tmp/base && python /path/to/this/benchmarks/data_digests.py --root . > /tmp/base.jsonl)
    python benchmarks/data_digests.py > /tmp/head.jsonl
    python benchmarks/data_digests.py --compare /tmp/base.jsonl /tmp/head.jsonl
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

#: Config overrides per recipe (a 100-step cap: truncations and terminations within the run).
RECIPES = {
    "default": ["env.max_steps=100"],
    "paper_literal": ["env.max_steps=100", "+experiment=paper_literal"],
    "cleaner": ["+experiment=cleaner", "train.warm_start=null", "algo.config.critic_warmup=2048",
                "algo.config.anchor_coeff=0.5", "env.n_envs=64", "env.max_steps=200",
                "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512", "env.generator_bank=8"],
}
ITERATIONS = 16


def _digest(tensors) -> str:
    digest = hashlib.sha256()
    for t in tensors:
        digest.update(t.detach().contiguous().cpu().numpy().tobytes())
    return digest.hexdigest()[:16]


def _batch_digest(batch) -> str:
    keys = sorted(batch.keys(include_nested=True, leaves_only=True), key=str)
    return f"{batch.numel()}:" + _digest(batch.get(k) for k in keys)


def fingerprint(recipe: str, root: Path) -> dict:
    """Digests of one short training of ``recipe`` with the code under ``root``."""
    import torch
    from hydra import compose, initialize_config_dir

    from components.training import loop as loop_module
    from components.training.loop import LoopConfig, train_loop
    from pipeline.builders import elite_marker, make_env, make_trainer, training_maps

    with initialize_config_dir(config_dir=str(root / "pipeline" / "conf"), version_base=None):
        cfg = compose("config", overrides=["train.progress=false", *RECIPES[recipe]])
    torch.manual_seed(int(cfg.seed))
    maps = training_maps(cfg)
    env = make_env(cfg, maps, seed=int(cfg.seed))
    eval_env = make_env(cfg, maps, n_envs=1 if len(maps) == 1 else 8, seed=int(cfg.seed) + 1)
    trainer = make_trainer(cfg, env)
    elite = elite_marker(cfg, env)
    seen: dict[str, list] = {"collected": [], "learned": [], "losses": [], "greedy": []}
    update = trainer.update

    def tapped_update(batch, *args, **kwargs):
        seen["learned"].append(_batch_digest(batch))
        losses = update(batch, *args, **kwargs)
        seen["losses"].append({k: float(v).hex() for k, v in sorted(losses.items())})
        return losses
    trainer.update = tapped_update
    learn = loop_module._learn

    def tapped_learn(batch, *args, **kwargs):  # every collected batch, all its keys
        seen["collected"].append(_batch_digest(batch))
        return learn(batch, *args, **kwargs)
    loop_module._learn = tapped_learn

    def on_metrics(metrics: dict, frames: int) -> None:
        seen["greedy"].append({k: float(v).hex() for k, v in sorted(metrics.items()) if k.startswith("greedy/")})

    frames = ITERATIONS * int(trainer.frames_per_batch)
    try:
        state = train_loop(env, trainer, LoopConfig(frames=frames, eval_every=2, progress=False),
                           eval_env=eval_env, elite=elite, on_metrics=on_metrics)
    finally:
        loop_module._learn = learn
    state_dict = trainer.state_dict()
    optim = state_dict["optim"]["state"]
    return {"bench": "data_digests", "recipe": recipe, **seen, "episodes": state.episodes,
            "frames": state.frames,
            "weights": _digest([*state_dict["actor"].values(), *state_dict["critic"].values()]),
            "optim": _digest(t for s in optim.values() for t in s.values() if torch.is_tensor(t))}


def compare(base_file: Path, head_file: Path) -> int:
    """Print one line per recipe saying whether the two files agree; exit status 1 if any differs."""
    def load(path: Path) -> dict:
        return {row["recipe"]: row for row in map(json.loads, path.read_text().splitlines()) if row}
    base, head = load(base_file), load(head_file)
    bad = 0
    for recipe in sorted(set(base) | set(head)):
        a, b = base.get(recipe), head.get(recipe)
        differ = sorted(k for k in set(a or {}) | set(b or {}) if (a or {}).get(k) != (b or {}).get(k))
        bad += bool(differ)
        print(json.dumps({"bench": "data_digests", "recipe": recipe, "equal": not differ, "differ": differ}))
    return int(bad > 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=str(Path(__file__).resolve().parents[1]),
                        help="the tree whose code runs (default: this one)")
    parser.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=list(RECIPES))
    parser.add_argument("--compare", nargs=2, metavar=("BASE", "HEAD"), help="compare two outputs of this script")
    args = parser.parse_args()
    if args.compare:
        sys.exit(compare(Path(args.compare[0]), Path(args.compare[1])))
    root = Path(args.root).resolve()
    sys.path.insert(0, str(root))
    import components  # noqa: F401  (before torch: the OpenMP wait policy)

    for recipe in args.recipes:
        print(json.dumps(fingerprint(recipe, root)), flush=True)


if __name__ == "__main__":
    main()
