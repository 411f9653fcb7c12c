"""Checks every task makes of the keys all tasks share (``seed``, ``device``), before any work.

Each failure is a :class:`~pipeline.errors.ConfigError`: one line naming the key, what was
expected and what was given, so ``seed=abc`` or ``device=cuda`` on a CPU build of torch
stop at once with exit status 2 instead of a traceback half-way through a run.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig

from pipeline.errors import ConfigError

#: Device types this project runs on (the env has a numba kernel for CPU, torch elsewhere).
DEVICE_TYPES = ("cpu", "cuda", "mps")


def check_seed(value: object) -> int:
    """``value`` if it is an integer >= 0 (NumPy's generators refuse negative seeds)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"seed: expected an integer >= 0, got {value!r}")
    return value


def _available(kind: str) -> str | None:
    """Why ``kind`` cannot be used by this torch build, or None when it can."""
    if kind == "cuda" and not torch.cuda.is_available():
        build = "a CPU-only build" if torch.version.cuda is None else f"a CUDA {torch.version.cuda} build"
        return f"torch {torch.__version__} is {build} and sees no CUDA GPU"
    mps = getattr(torch.backends, "mps", None)
    if kind == "mps" and not (mps is not None and mps.is_available()):
        return f"torch {torch.__version__} has no usable MPS device here"
    return None


def check_device(value: object) -> str:
    """``value`` if it names a device type this torch build can use (``cpu``, ``cuda[:N]``, ``mps``)."""
    if not isinstance(value, str):
        raise ConfigError(f"device: expected one of {list(DEVICE_TYPES)} (cuda:N for a GPU), got {value!r}")
    try:
        device = torch.device(value)
    except (RuntimeError, ValueError):
        device = None
    if device is None or device.type not in DEVICE_TYPES:
        raise ConfigError(f"device: expected one of {list(DEVICE_TYPES)} (cuda:N for a GPU), got {value!r}")
    why = _available(device.type)
    if why is not None:
        raise ConfigError(f"device: expected 'cpu' here ({why}), got {value!r}; for a GPU install torch "
                          "for your CUDA first (README, GPU)")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"device: expected cuda:0..cuda:{torch.cuda.device_count() - 1}, got {value!r}")
    return value


def check_run_config(cfg: DictConfig) -> None:
    """The shared keys of ``cfg`` (``seed``, ``device``); raises ConfigError on the first bad one."""
    check_seed(cfg.get("seed"))
    check_device(cfg.get("device"))
