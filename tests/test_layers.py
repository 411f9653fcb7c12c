"""The house rules of the source tree, read from the code itself so that they stay true.

- Imports run one way: ``benchmarks`` and ``studies`` over ``pipeline`` over ``components``;
  inside ``components``, ``env`` (with its maps) at the bottom; inside ``pipeline``, the
  config layer (``settings``) at the bottom and the command line at the top. A late import
  inside a function counts as much as one at the top of a file.
- No import cycle between files.
- No folder of source holds more than about 12 files; no source file is over 400 lines.
- ``ConfigError`` (a bad config value) is raised by the config layer and the few builders
  that pair settings with components, not by the tasks.

``docs/architecture.md`` draws the same layers.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("components", "pipeline", "studies", "benchmarks")
#: Rank of each top-level package: a file may import only from its own package or lower ranks.
TOP_RANK = {"components": 0, "pipeline": 1, "studies": 2, "benchmarks": 3}
#: Inside ``components``: a package imports only packages of a lower rank (or itself). Two packages of
#: one rank are independent of each other.
COMPONENT_RANK = {"env": 0, "policies": 0, "evaluation": 1, "transforms": 2, "tracking": 2, "training": 3,
                  "planners": 4, "peers": 4}
#: Inside ``pipeline``: the config layer at the bottom, the entry points at the top.
PIPELINE_RANK = {"settings": 0, "build": 1, "runs": 1, "evaluate": 2, "train": 3, "plan": 3, "watch": 3,
                 "study": 4, "run": 5, "ui": 5, "ship_policy": 5, "notebook": 6}
MAX_FILES, MAX_LINES = 12, 400


def _sources() -> list[Path]:
    return sorted(p for top in TOPS for p in (ROOT / top).rglob("*.py") if "__pycache__" not in p.parts)


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p) for p in _sources()}


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (absolute names): ``from a.b import c`` counts as ``a.b.c`` when
    that is a module (``from components.transforms.ops import observations_numba``), else as ``a.b``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = {f"{node.module}.{alias.name}" for alias in node.names} & MODULES
            found.update(subs or {node.module})
    return {m for m in found if m.split(".")[0] in TOPS}


GRAPH = {_module(p): _imports(p) for p in _sources()}


def _rank_within(module: str) -> tuple[str, int] | None:
    """(``components`` or ``pipeline``, the rank of the module's part there), or None."""
    parts = module.split(".")
    table = {"components": COMPONENT_RANK, "pipeline": PIPELINE_RANK}.get(parts[0])
    if table is None or len(parts) < 2:
        return None
    if parts[1] not in table:
        raise AssertionError(f"{module}: a part of {parts[0]} the layer tables do not know; add it to test_layers.py")
    return parts[0], table[parts[1]]


def _wrong_way(source: str, target: str) -> str | None:
    top_s, top_t = source.split(".")[0], target.split(".")[0]
    if TOP_RANK[top_t] > TOP_RANK[top_s]:
        return f"{top_s} imports {top_t}, a layer above it"
    if top_s != top_t:
        return None
    inner_s, inner_t = _rank_within(source), _rank_within(target)
    if inner_s is None or inner_t is None:
        return None
    same_part = source.split(".")[1] == target.split(".")[1]
    if not same_part and inner_t[1] >= inner_s[1]:
        return f"{source.split('.')[1]} (rank {inner_s[1]}) imports {target.split('.')[1]} (rank {inner_t[1]})"
    return None


def test_layers__imports_run_one_way_down():
    wrong = [f"{src} -> {dst}: {why}" for src, targets in GRAPH.items() for dst in sorted(targets)
             if (why := _wrong_way(src, dst)) is not None]
    assert not wrong, "\n".join(wrong)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_layers__no_import_cycle_between_files():
    assert _cycles(GRAPH) == []


def test_layers__the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_layers__wrong_way_imports_are_named():
    assert _wrong_way("components.env.env", "pipeline.build") == "components imports pipeline, a layer above it"
    assert _wrong_way("components.env.viewer", "components.evaluation.live") is not None
    assert _wrong_way("pipeline.settings.load", "pipeline.train.session") is not None
    assert _wrong_way("studies.runs", "pipeline.train") is None


def test_layers__folders_stay_small():
    counts: dict[Path, int] = defaultdict(int)
    for path in _sources():
        counts[path.parent] += path.name != "__init__.py"
    crowded = {str(folder.relative_to(ROOT)): n for folder, n in counts.items() if n > MAX_FILES}
    assert not crowded, f"folders of more than {MAX_FILES} source files: {crowded}"


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_layers__files_stay_short(path):
    lines = path.read_text().count("\n")
    assert lines <= MAX_LINES, f"{path.relative_to(ROOT)}: {lines} lines (at most {MAX_LINES}: split it by concept)"


#: Where a ConfigError may be raised: the config layer, and the builders that pair settings with
#: components (a transform or planner that refuses what it is given) or open a run.
CONFIG_ERROR_HOMES = ("pipeline/settings/", "pipeline/build.py", "pipeline/runs/tracking.py",
                      "pipeline/study/storage.py", "pipeline/train/session.py", "pipeline/train/warm_start.py",
                      "pipeline/watch.py", "pipeline/evaluate/task.py", "studies/")


def test_layers__config_errors_come_from_the_config_layer():
    raised = [str(p.relative_to(ROOT)) for p in _sources() if "raise ConfigError" in p.read_text()]
    strays = [p for p in raised if not p.startswith(CONFIG_ERROR_HOMES)]
    assert not strays, f"ConfigError raised outside the config layer: {strays}"
