"""User-facing errors of the command line: one clear line, no traceback, non-zero exit."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config value that cannot be used; the message names the key and the allowed values."""


def positive_int(value: object, key: str) -> int:
    """``value`` if it is a positive integer; else ConfigError naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{key}: expected a positive integer, got {value!r}")
    return value
