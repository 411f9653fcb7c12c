"""An older commit's ``components`` package, importable beside today's, for in-process A/B timings.

On a shared machine two processes timed one after the other see different loads; two envs
stepped in turn inside one process see the same. ``load_components(commit)`` extracts
``components/`` of ``commit`` (``git archive``) into a temporary folder as the package
``components_base`` (its own imports rewritten to it) and imports it.
"""

from __future__ import annotations

import importlib
import io
import re
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
_IMPORTS = re.compile(r"(?m)^(\s*)(from|import) components\b")


def load_components(commit: str, name: str = "components_base") -> ModuleType:
    """``components`` as of ``commit``, imported as the package ``name``.

    Raises:
        ValueError: ``commit`` is not a commit of this repository.
    """
    if name in sys.modules:
        return sys.modules[name]
    proc = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "components"], capture_output=True)
    if proc.returncode != 0:
        raise ValueError(f"commit: expected a commit of {ROOT}, got {commit!r} ({proc.stderr.decode().strip()})")
    folder = Path(tempfile.mkdtemp(prefix="components-base-"))
    with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
        tar.extractall(folder, filter="data")
    (folder / "components").rename(folder / name)
    for path in (folder / name).rglob("*.py"):
        path.write_text(_IMPORTS.sub(rf"\1\2 {name}", path.read_text()))
    sys.path.insert(0, str(folder))
    return importlib.import_module(name)
