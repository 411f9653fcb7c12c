"""Checkpoints: atomic writes, ``weights_only=True`` loads, RNG state for an exact resume."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

FORMAT = "cleaning-robot-checkpoint/1"


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically: a crash mid-write leaves the previous file intact."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, **state}, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load a checkpoint written by ``save_checkpoint`` (tensors and plain containers only).

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is not a checkpoint of this project.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {str(path)!r}: no such file; expected a .pt file written by training")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - any unpickling failure means "not ours"
        raise ValueError(f"checkpoint {str(path)!r}: cannot be read ({type(err).__name__}: {err})") from err
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        found = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"checkpoint {str(path)!r}: expected format {FORMAT!r}, got {found!r}")
    return state


def rng_state(env_generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    """The torch RNG state (and the env's own generator's) as tensors."""
    state = {"torch": torch.get_rng_state()}
    if env_generator is not None:
        state["env"] = env_generator.get_state()
    return state


def restore_rng(state: dict[str, torch.Tensor], env_generator: torch.Generator | None = None) -> None:
    torch.set_rng_state(state["torch"])
    if env_generator is not None and "env" in state:
        env_generator.set_state(state["env"])
