"""Ship a trained policy in the package: ``python -m pipeline.ship_policy CHECKPOINT [NAME]``.

Writes ``components/policies/<NAME>.pt`` (default ``cleaner``): the checkpoint's acting
network, its ``policy_spec`` and variant, and where it came from; no critic, optimiser or
RNG state, so the file stays a few tens of kB. ``eval.planners=[<NAME>]`` then runs it
(after a registry entry, see ``pipeline/conf/planners/registry.yaml``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import components  # noqa: F401  (first: the OpenMP wait policy)
from components.training.checkpoints.files import load_checkpoint, previous_path, save_checkpoint

POLICIES = Path(components.__file__).parent / "policies"


def ship(checkpoint: str | Path, name: str = "cleaner", folder: Path = POLICIES) -> Path:
    """Write the slim policy file of ``checkpoint`` as ``<folder>/<name>.pt`` (the package's policies)."""
    state = load_checkpoint(checkpoint)
    trainer = state.get("trainer", {})
    if "actor" not in trainer:
        raise ValueError(f"checkpoint {str(checkpoint)!r}: expected a PPO checkpoint with 'actor' weights")
    config = state.get("config", {})
    slim = {"trainer": {"actor": trainer["actor"]}, "policy_spec": state["policy_spec"], "algo": state.get("algo"),
            "variant": state["variant"], "loop": state.get("loop", {}),
            "source": {"checkpoint": Path(checkpoint).name, "seed": config.get("seed"),
                       "env": config.get("env"), "algo": config.get("algo"), "train": config.get("train")}}
    path = save_checkpoint(Path(folder) / f"{name}.pt", slim)
    previous_path(path).unlink(missing_ok=True)  # git holds the old weights; no stray file to commit
    return path


def main(argv: list[str]) -> int:
    if not 1 <= len(argv) <= 2:
        print("usage: python -m pipeline.ship_policy CHECKPOINT [NAME]", file=sys.stderr)
        return 2
    try:
        path = ship(*argv)
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({path.stat().st_size / 1024:.1f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
