"""Ship a trained policy in the package: ``python -m pipeline.ship_policy CHECKPOINT [NAME]``.

Writes ``components/policies/<NAME>.pt`` (default ``cleaner``): the checkpoint's acting
network, its ``policy_spec`` and variant, and where it came from; no critic, optimiser or
RNG state, so the file stays a few tens of kB. ``eval.planners=[<NAME>]`` then runs it
(after a registry entry, see ``pipeline/conf/planners/registry.yaml``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import components  # noqa: F401  (first: the OpenMP wait policy)
from components.training.run_state.checkpoint import load_checkpoint, previous_path, save_checkpoint

POLICIES = Path(components.__file__).parent / "policies"
#: A shipped policy's name: a file name in the package's policies folder and a registry name.
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")


def check_name(name: object) -> str:
    """``name`` if it is a plain name (letters, digits, ``_``, ``-``; not starting with ``_`` or ``-``).

    An empty name would write ``.pt``, ``..`` or a ``/`` would write outside the policies folder.
    """
    if not isinstance(name, str) or NAME.fullmatch(name) is None:
        raise ValueError(f"NAME: expected a plain name of letters, digits, '_' and '-' such as 'cleaner' (it "
                         f"becomes components/policies/NAME.pt and a registry name), got {name!r}")
    return name


def ship(checkpoint: str | Path, name: str = "cleaner", folder: Path = POLICIES) -> Path:
    """Write the slim policy file of ``checkpoint`` as ``<folder>/<name>.pt`` (the package's policies).

    Raises:
        ValueError: a name that is not a plain name (:func:`check_name`), or not a PPO checkpoint.
        FileNotFoundError: no such checkpoint.
    """
    check_name(name)
    state = load_checkpoint(checkpoint)
    trainer = state.get("trainer", {})
    missing = [k for k in ("policy_spec", "variant") if k not in state]
    if not isinstance(trainer, dict) or "actor" not in trainer or missing:
        raise ValueError(f"checkpoint {str(checkpoint)!r}: expected a PPO training checkpoint with 'actor' weights, "
                         "its policy_spec and variant")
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
