"""Command-line checks made before Hydra composes the config, which it would report in a page of text.

``python -m pipeline.run`` calls :func:`argv_problem` first: an unknown group option
(``variant=nope``), an override Hydra cannot parse or apply, or a ``hydra.run.dir`` that
cannot be written is refused in one line (exit status 2).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def group_options(group: str, conf_dir: Path = CONF_DIR) -> list[str]:
    """The option names of a config group (its folder's yaml files; ``_name`` files are shared parts)."""
    return sorted(p.stem for p in (conf_dir / group).glob("*.yaml") if not p.stem.startswith("_"))


def one_line(text: object, limit: int = 400) -> str:
    """``text`` on one line (a message over several lines joined), at most ``limit`` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def _raw_tree(conf_dir: Path):
    """The raw config tree: the root config plus the default group options."""
    from omegaconf import DictConfig, OmegaConf

    root = OmegaConf.load(conf_dir / "config.yaml")
    for entry in root.get("defaults", []):
        if isinstance(entry, DictConfig):
            for group, option in entry.items():
                path = conf_dir / group / f"{option}.yaml"
                node = OmegaConf.load(path)
                if path.read_text().startswith("# @package _global_"):  # e.g. task/train.yaml sets env.start
                    root = OmegaConf.merge(root, node)
                else:
                    root[group] = node[group] if group in node and len(node) == 1 else node
    return root


def _keys(node, prefix: str = "") -> list[str]:
    from omegaconf import DictConfig

    out = []
    for key in node:
        if str(key).startswith("_") or key == "defaults":
            continue
        name = f"{prefix}{key}"
        out.append(name)
        value = node._get_node(key)
        if isinstance(value, DictConfig):
            out += _keys(value, f"{name}.")
    return out


def nearest_keys(key: str, conf_dir: Path = CONF_DIR, n: int = 3) -> list[str]:
    """The valid keys closest to ``key`` (for an unknown key's message)."""
    import difflib

    keys = _keys(_raw_tree(conf_dir))
    same_section = [k for k in keys if k.rsplit(".", 1)[0] == key.rsplit(".", 1)[0] and "." in key]
    return difflib.get_close_matches(key, keys, n=n, cutoff=0.6) or difflib.get_close_matches(
        key, same_section, n=n, cutoff=0.0) or [k for k in keys if "." not in k][:8]


def _looks_applicable(overrides: Sequence[str], conf_dir: Path) -> bool:
    """A cheap first look: every plain ``key=value`` names a key of the raw config tree (root
    config plus the default group options) and sets no section to a scalar."""
    from omegaconf import DictConfig, OmegaConf

    root = _raw_tree(conf_dir)
    for arg in overrides:
        key, _, value = arg.partition("=")
        if key[:1] in "+~" or key.startswith("hydra") or (conf_dir / key).is_dir():
            continue
        node = OmegaConf.select(root, key, default="@@missing@@", throw_on_missing=False)
        if isinstance(node, str) and node == "@@missing@@":
            return False
        if isinstance(node, DictConfig) and not value.lstrip().startswith("{"):
            return False
    return True


def check_overrides(argv: Sequence[str], conf_dir: Path = CONF_DIR) -> str | None:
    """The error line for overrides Hydra cannot parse or apply (an unknown key, bad syntax), or None.

    Syntax is checked one override at a time; when a key looks unknown (or ``+experiment``
    may add keys), the config is composed once with Hydra's compose API: what fails there
    fails the same way in ``@hydra.main``, which would print it over several lines with
    exit status 1.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException, OverrideParseException
    from omegaconf.errors import OmegaConfBaseException

    overrides = [a for a in argv if not a.startswith("-")]
    parser = OverridesParser.create()
    for arg in overrides:
        try:
            parser.parse_overrides([arg])
        except OverrideParseException as err:
            reason = one_line(err).split(" See https://")[0]
            hint = "quote lists as 'key=[a,b]'"
            if "LexerNoViableAlt" in reason or "token recognition" in reason:  # a character Hydra's grammar lacks
                key, _, value = arg.partition("=")
                hint = f"quote a value with such characters, e.g. '{key}=\"{value}\"' in the shell"
            return f"cannot read the override {arg!r}: {reason} (expected key=value; {hint})"
    if _looks_applicable(overrides, conf_dir):
        return None
    try:
        with initialize_config_dir(config_dir=str(conf_dir.resolve()), version_base=None):
            compose("config", overrides=overrides, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as err:
        message = one_line(err)
        if message.startswith("Could not override '"):  # Hydra suggests +key, which adds a key nothing reads
            key = message.split("'", 2)[1]
            return (f"Could not override {key!r}: no such key; the nearest valid keys are {nearest_keys(key, conf_dir)} "
                    "(a '+' before a new key adds one that nothing reads)")
        return message
    return None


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


def output_problem(argv: Sequence[str]) -> str | None:
    """The error line for a ``hydra.run.dir`` that cannot be written (Hydra makes it before any of
    this project's code runs, and reports a failure as a traceback), or None."""
    from pipeline.settings.errors import ConfigError
    from pipeline.settings.train import writable_folder

    given = [a.split("=", 1)[1] for a in argv if a.startswith("hydra.run.dir=")]
    if not given or "${" in given[-1]:
        return None
    try:
        writable_folder(given[-1], "hydra.run.dir")
    except ConfigError as err:
        return str(err)
    return None


def argv_problem(argv: Sequence[str]) -> str | None:
    """The first problem of the command line, or None: group options, overrides, the output folder."""
    return check_group_choices(argv) or (check_overrides(argv) if "--help" not in argv else None) \
        or output_problem(argv)
