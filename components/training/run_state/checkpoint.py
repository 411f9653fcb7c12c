"""Checkpoints: atomic writes that keep the previous one, ``weights_only=True`` loads, RNG state.

``save_checkpoint`` writes ``last.pt`` through a temporary file that is synced and then
renamed over it, after the old ``last.pt`` has been kept as ``last.prev.pt``: a crash at
any moment (even ``kill -9`` mid-write) leaves a complete ``last.pt`` or, at worst, the
previous checkpoint; :func:`load_latest` falls back to it when ``last.pt`` is missing or
damaged (a full disk, a copy cut short).

What a resume restores: the trainer (weights, optimiser, schedules), the loop's counters,
torch's global RNG and the env's own generator. The env's in-flight episodes and the
collector's carried state are not saved: a resumed run starts fresh episodes, so its
metrics follow the uninterrupted run's statistically, not bit for bit.
"""

from __future__ import annotations

import logging
import os
import shutil
from pathlib import Path
from typing import Any

import torch

FORMAT = "cleaning-robot-checkpoint/1"
log = logging.getLogger(__name__)


def previous_path(path: str | Path) -> Path:
    """Where the checkpoint before ``path`` is kept: ``last.pt`` -> ``last.prev.pt``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.prev{path.suffix}")


def _write_synced(state: dict[str, Any], tmp: Path) -> None:
    with open(tmp, "wb") as handle:
        try:
            torch.save(state, handle)
        except RuntimeError as err:
            # A full disk fails torch's zip writer twice: the OSError of the write, then, while
            # closing the archive, a RuntimeError ("unexpected pos"). The OSError is the cause.
            cause = err.__context__
            if isinstance(cause, OSError):
                raise cause from None
            raise
        handle.flush()
        os.fsync(handle.fileno())


def save_checkpoint(path: str | Path, state: dict[str, Any]) -> Path:
    """Write ``state`` to ``path`` atomically, keeping the file it replaces at :func:`previous_path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    _write_synced({"format": FORMAT, **state}, tmp)
    if path.is_file():
        prev, prev_tmp = previous_path(path), path.with_name(path.name + ".prev.tmp")
        prev_tmp.unlink(missing_ok=True)
        try:
            os.link(path, prev_tmp)  # a second name for the old file: last.pt never goes missing
        except OSError:
            shutil.copyfile(path, prev_tmp)
        os.replace(prev_tmp, prev)
    os.replace(tmp, path)
    return path


def load_latest(path: str | Path) -> tuple[dict[str, Any], Path]:
    """The newest readable checkpoint of ``path``: itself, else its :func:`previous_path`.

    Returns:
        The state and the file it came from.

    Raises:
        FileNotFoundError: neither file exists.
        ValueError: no readable checkpoint; the message gives each file's problem.
    """
    path = Path(path)
    problems = []
    for candidate in (path, previous_path(path)):
        if not candidate.is_file():
            continue
        try:
            state = load_checkpoint(candidate)
        except ValueError as err:
            problems.append(str(err))
            continue
        if candidate != path:
            log.warning("%s; resuming from the previous checkpoint %s", problems[-1] if problems
                        else f"checkpoint {str(path)!r}: missing", candidate)
        return state, candidate
    if not problems:
        raise FileNotFoundError(f"checkpoint {str(path)!r}: no such file; expected a .pt file written by training")
    raise ValueError("; ".join(problems) + " (and no readable previous checkpoint)")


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
        reason = _reason(err)
        raise ValueError(f"checkpoint {str(path)!r}: cannot be read, expected a .pt file written by training "
                         f"({type(err).__name__}: {reason})") from err
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        found = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise ValueError(f"checkpoint {str(path)!r}: expected format {FORMAT!r}, got {found!r}")
    return state


def _reason(err: Exception) -> str:
    """The gist of a ``torch.load`` failure in one short line (its unpickler advice left out)."""
    text = str(err)
    if "WeightsUnpickler error:" in text:
        text = text.split("WeightsUnpickler error:", 1)[1].split("Check the documentation", 1)[0]
    return " ".join(text.split())[:160]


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
