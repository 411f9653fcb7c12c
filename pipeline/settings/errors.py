"""The one kind of error the config layer raises, and the value checks every section shares.

A :class:`ConfigError` is what the user asked for that cannot be used: one line naming the
key, what was expected and what was given (``env.n_envs: expected a positive integer, got
0``). ``python -m pipeline.run`` prints it on one line and exits with status 2.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from omegaconf import ListConfig


class ConfigError(ValueError):
    """A config value that cannot be used; the message names the key and the allowed values."""


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def positive_int(value: object, key: str) -> int:
    """``value`` if it is a positive integer; else ConfigError naming ``key``."""
    if not _is_int(value) or value < 1:  # type: ignore[operator]
        raise ConfigError(f"{key}: expected a positive integer, got {value!r}")
    return int(value)  # type: ignore[arg-type]


def optional_positive_int(value: object, key: str) -> int | None:
    """``value`` as a positive integer, or None (``null``)."""
    return None if value is None else positive_int(value, key)


def non_negative_int(value: object, key: str, meaning: str = "") -> int:
    """``value`` if it is an integer >= 0 (``meaning`` explains 0 in the message)."""
    if not _is_int(value) or value < 0:  # type: ignore[operator]
        hint = f" ({meaning})" if meaning else ""
        raise ConfigError(f"{key}: expected an integer >= 0{hint}, got {value!r}")
    return int(value)  # type: ignore[arg-type]


def boolean(value: object, key: str) -> bool:
    """``value`` if it is ``true`` or ``false``.

    Hydra reads ``true``/``false`` as booleans; ``no``, ``off`` or ``0`` stay strings or
    numbers, and ``bool("no")`` is True: they are refused, not guessed.
    """
    if not isinstance(value, bool):
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    return value


def booleans_as_shipped(section: Any, shipped: Any, key: str) -> None:
    """Refuse a non-boolean wherever the shipped config has ``true``/``false``, in ``section`` and below.

    For sections whose values go on to a constructor as they are (planner arguments, a
    study's own keys), where ``bool("no")`` would quietly read as True.

    Args:
        section: the composed section (a mapping; anything else is left alone).
        shipped: the same section as the project ships it (its YAML file).
        key: the section's dotted name, for the message.
    """
    if not isinstance(section, Mapping) or not isinstance(shipped, Mapping):
        return
    for name, default in shipped.items():
        if name not in section or str(name).startswith("_"):
            continue
        if isinstance(default, bool):
            boolean(section[name], f"{key}.{name}")
        else:
            booleans_as_shipped(section[name], default, f"{key}.{name}")


def number(value: object, key: str, *, minimum: float | None = None, allow_none: bool = False,
           what: str = "a number") -> float | None:
    """``value`` as a finite float (``>= minimum`` when given), or None when ``allow_none``."""
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value == value \
        and abs(value) != float("inf") and (minimum is None or value >= minimum)
    if not ok:
        bound = f" >= {minimum:g}" if minimum is not None else ""
        null = " or null" if allow_none else ""
        raise ConfigError(f"{key}: expected {what}{bound}{null}, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def names(value: object, key: str, what: str, *, allowed: Sequence[str] | None = None,
          empty: bool = False, noun: str = "name") -> tuple[str, ...]:
    """``value`` as a tuple of distinct non-empty names (a single name counts as a list of one).

    Args:
        value: the config value.
        key: the key, for the message.
        what: what the names are ("planner names from [...]").
        allowed: the only names accepted (None: any).
        empty: whether an empty list is accepted.
        noun: what one name is, for the messages ("planner").
    """
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (ListConfig, list, tuple)) or not all(isinstance(v, str) and v for v in value) \
            or (not value and not empty):
        raise ConfigError(f"{key}: expected a list of {what}, got {value!r}")
    out = tuple(str(v) for v in value)
    if allowed is not None:
        unknown = [n for n in out if n not in allowed]
        if unknown:
            raise ConfigError(f"{key}: unknown {noun} {unknown[0]!r}; expected names from {sorted(allowed)}")
    if len(set(out)) != len(out):
        raise ConfigError(f"{key}: expected each {noun} once, got {list(out)}")
    return out


def choice(value: object, key: str, allowed: Sequence[str]) -> str:
    """``value`` if it is one of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(f"{key}: expected one of {list(allowed)}, got {value!r}")
    return value


def mapping(value: Any, key: str, example: str) -> dict[str, Any]:
    """``value`` as a plain dict (``None``: empty); ConfigError unless it is a mapping."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: expected a mapping such as {example}, got {value!r}")
    return dict(value)


def listed(value: Any, key: str, kind: type | tuple[type, ...] = (int, str)) -> list[Any]:
    """``value`` as a non-empty list of ``kind``; else ConfigError naming ``key``."""
    items = list(value) if value is not None and not isinstance(value, (str, int, float)) else None
    if not items or any(isinstance(v, bool) or not isinstance(v, kind) for v in items):
        raise ConfigError(f"{key}: expected a non-empty list, e.g. [0, 1, 2], got {value!r}")
    return items
