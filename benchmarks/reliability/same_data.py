"""Same data before and after a change: a short training run, bit for bit, against a base commit.

Usage: ``python benchmarks/reliability/same_data.py [--base COMMIT] [--recipes default paper_literal]``.

A speed-up of the env, its transforms, the policy's forward or the collector must not change
one bit of what is learned. Those bits follow the machine's float kernels (docs/reliability.md,
"What is reproducible"), so they are compared on one machine, in one run: the working tree and
``COMMIT`` (default ``HEAD``; its whole tree, ``git archive``) each run the short training of
``tests/training/test_trajectories.py`` (``fingerprint``: 10 iterations of each recipe, the
digests of every collected batch, of every batch an update received and of the final weights)
in a fresh process, and one JSON line per recipe says whether they are identical and where
they first differ. The fingerprint code is today's; the env, trainer and config are each tree's.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FINGERPRINT = ROOT / "tests" / "training" / "test_trajectories.py"
RECIPES = ("default", "paper_literal")


def extract(commit: str, into: Path) -> Path:
    """The tree of ``commit`` (``git archive``) under ``into``; raises ValueError for an unknown commit."""
    proc = subprocess.run(["git", "-C", str(ROOT), "archive", commit], capture_output=True)
    if proc.returncode != 0:
        raise ValueError(f"--base: expected a commit of {ROOT}, got {commit!r} ({proc.stderr.decode().strip()})")
    with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
        tar.extractall(into, filter="data")
    return into


def emit(root: Path, recipes: list[str]) -> None:
    """Print ``{recipe: fingerprint}`` of the tree at ``root`` as one JSON line (run in a child)."""
    sys.path.insert(0, str(root))
    import components  # noqa: F401  (before torch: the OpenMP wait policy)

    spec = importlib.util.spec_from_file_location("trajectory_fingerprint", FINGERPRINT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.CONF = root / "pipeline" / "conf"  # that tree's config, not today's
    print(json.dumps({name: module.fingerprint(name) for name in recipes}))


def run_tree(root: Path, recipes: list[str]) -> dict:
    cmd = [sys.executable, __file__, "--emit", str(root), "--recipes", *recipes]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root)
    if proc.returncode != 0:
        raise RuntimeError(f"the fingerprint of {root} failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def first_difference(a: list[str], b: list[str]) -> int | None:
    """The index of the first differing digest (or the shorter length), None when equal."""
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return i
    return None if len(a) == len(b) else min(len(a), len(b))


def compare(base: dict, today: dict) -> dict:
    out = {"equal": base["collected"] == today["collected"] and base["learned"] == today["learned"]
           and base["weights"] == today["weights"]}
    for key in ("collected", "learned"):
        out[f"{key}_first_difference"] = first_difference(base[key], today[key])
    out["weights_equal"] = base["weights"] == today["weights"]
    out["episodes"] = {"base": base["episodes"], "today": today["episodes"]}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="HEAD", help="the commit to compare with (default HEAD)")
    parser.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=RECIPES)
    parser.add_argument("--emit", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.emit is not None:
        emit(args.emit, args.recipes)
        return
    import torch

    with tempfile.TemporaryDirectory(prefix="same-data-") as tmp:
        try:
            base_root = extract(args.base, Path(tmp))
        except ValueError as err:
            sys.exit(f"error: {err}")
        base = run_tree(base_root, args.recipes)
    today = run_tree(ROOT, args.recipes)
    for name in args.recipes:
        print(json.dumps({"bench": "same_data", "recipe": name, "base": args.base,
                          "cpu_capability": torch.backends.cpu.get_cpu_capability(),
                          **compare(base[name], today[name])}))


if __name__ == "__main__":
    main()
