"""Same data before and after a change: a short training run, bit for bit, against a base commit.

Usage: ``python benchmarks/reliability/same_data.py [--base COMMIT] [--recipes default paper_literal]``.

A speed-up of the env, its transforms, the policy's forward or the collector must not change
one bit of what is learned. Those bits follow the machine's float kernels (docs/reliability.md,
"What is reproducible"), so they are compared on one machine, in one run: the working tree and
``COMMIT`` (default ``HEAD``; its whole tree, ``git archive``) each run the short training of
``training_digests.fingerprint`` (16 iterations of each recipe: the digests of every collected
batch, every batch an update received, every update's losses, the greedy checks, the final
weights and optimiser state) in a fresh process, and one JSON line per recipe says whether
they are identical and where they first differ. The fingerprint code is today's; the env,
trainer and config are each tree's (a tree from before the config layer works too).
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from benchmarks.reliability.training_digests import RECIPES, fingerprint  # noqa: E402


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
    sys.path.insert(0, str(root))  # that tree's components and pipeline, today's fingerprint
    import components  # noqa: F401  (before torch: the OpenMP wait policy)

    print(json.dumps({name: fingerprint(name, root) for name in recipes}))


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
    """Whether two fingerprints are identical, and for each digest list where it first differs."""
    differ = sorted(k for k in set(base) | set(today) if base.get(k) != today.get(k))
    out: dict = {"equal": not differ, "differ": differ}
    for key in ("collected", "learned"):
        out[f"{key}_first_difference"] = first_difference(base.get(key, []), today.get(key, []))
    out["weights_equal"] = base.get("weights") == today.get("weights")
    out["episodes"] = {"base": base.get("episodes"), "today": today.get("episodes")}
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
