"""User-facing errors of the command line: one clear line, no traceback, non-zero exit."""

from __future__ import annotations


class ConfigError(ValueError):
    """A config value that cannot be used; the message names the key and the allowed values."""
