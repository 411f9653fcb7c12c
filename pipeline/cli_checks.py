"""Command-line checks Hydra would report in a page of text: one clear line instead."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

CONF_DIR = Path(__file__).parent / "conf"


def group_options(group: str, conf_dir: Path = CONF_DIR) -> list[str]:
    """The option names of a config group (its folder's yaml files; ``_name`` files are shared parts)."""
    return sorted(p.stem for p in (conf_dir / group).glob("*.yaml") if not p.stem.startswith("_"))


def check_group_choices(argv: Sequence[str], conf_dir: Path = CONF_DIR) -> str | None:
    """The error line for the first ``group=option`` naming no option of that group, or None."""
    groups = {p.name for p in conf_dir.iterdir() if p.is_dir()}
    for arg in argv:
        key, sep, value = arg.partition("=")
        key = key.lstrip("+~")
        if sep and key in groups and value:
            options = group_options(key, conf_dir)
            if value not in options:
                return f"{key}: expected one of {options}, got {value!r}"
    return None


def study_alias(argv: Sequence[str]) -> list[str]:
    """``task=study`` (the old flat study) is an alias of ``study=shaping`` (or of the ``study=`` given)."""
    if "task=study" not in argv:
        return list(argv)
    rest = [a for a in argv if a != "task=study"]
    return rest if any(a.startswith("study=") for a in rest) else [*rest, "study=shaping"]
