"""This project's PPO against the best peers a skilled user would write, interleaved, per task.

The peers (``STACKS``; a task runs those of its ``Task.stacks``):

- ``this``: this project's trainer through the main job's own ``train`` (``CleaningEnv``
  under the variant's TorchRL transforms, MLflow logging included).
- ``sb3``: SB3 on that same env, reached through ``components.peers.CleaningVecEnv`` (one
  batched call a step): the peer pays for our env's per-step cost. Row ``sb3/transforms``.
- ``sb3-numba``: SB3 on the peers' own batched numba env (``benchmarks/peers/env.py``, an SB3
  ``VecEnv`` in ``benchmarks/peers/sb3.py``), which takes nothing from ``components/`` but the
  loaded map and equals ``CleaningEnv`` under ``variant=all`` step for step
  (``tests/benchmarks/test_peer_env.py``). Row ``sb3/numba``.
- ``cleanrl``: a CleanRL-style single-file PPO in plain torch on that env
  (``benchmarks/peers/cleanrl.py``), its greedy check on plain tensors. Row ``cleanrl/numba``.
- ``cleanrl-es``: the same with the paper's elite set (it learns only from finished
  episodes). Row ``cleanrl-es/numba``.

Every trainer uses the task's PPO settings from one config (frames a batch and envs, so SB3's
``n_steps``; minibatch, epochs, lr, gamma, GAE lambda, clip, entropy and value coefficients,
grad norm) and the same networks. Tasks (``TASKS``, ``--tasks``):

- ``empty5x5``: the paper's ``variant=all`` read literally (``+experiment=paper_literal``:
  one empty 5x5, fixed start, the raw DNUT offset), with its ES hold and MLflow logging on our
  side (SB3 learns from every transition: it has no elite set); 8192 frames a batch from
  512 envs x 16 steps, minibatch 4096, 2 epochs, lr 3e-3, MLP 2x64 relu, and a greedy
  check of the policy after every update; solved = a greedy episode cleans the map within
  26 steps. SB3's ``PPO`` with ``"MlpPolicy"``. All five stacks.
- ``cleaner``: the learned-cleaner recipe ``+experiment=cleaner`` (generated rooms 8-24
  tiles a side, random starts, ``variant=cleaner``'s observations and mask of legal moves;
  1024 envs x 16 steps, minibatch 4096, 2 epochs, lr 1e-4; the ``MoveScorer`` actor over a
  masked categorical and an MLP 128x128 relu critic) without its warm start
  (``train.warm_start=null``) and with the actor learning from the first batch
  (``algo.config.critic_warmup=0``), through the main job's ``train`` (MLflow logging and
  checkpoints included). The peer (``sb3`` only: the peers' env is ``variant=all`` on one map)
  is sb3-contrib's ``MaskablePPO`` reading the env's own ``action_mask``
  (``NumpyBatchedEnv(mask_key=...)``), its logits from the same ``MoveScorer``
  (``components.peers.logits_policy.LogitsNetPolicy``), its critic SB3's MLP 128x128 relu,
  both at torch's default initialisation. There is no "solved" here: only the frames/s runs
  (``seconds_to_solve`` / ``frames_to_solve`` and the solve ratio are null).

Every run is a fresh process (``--one``, internal), which first warms up (one batch of the
same stack: numba kernels, imports) and then times: for a task with a target, a run until
solved (time and frames to solve); then a fixed budget without checks (end-to-end
frames/s). The stacks run interleaved, in ``Task.stacks`` order for an even seed and in
reverse for an odd one, so load from other jobs falls on all alike. One JSON line per run
(``stack``, ``trainer``, ``env``, ``algo``, ``solved``, ``seconds_to_solve``,
``frames_to_solve``, ``frames_per_s``), then one summary line per task: the medians per
stack, ``peers`` (every peer's medians), the fastest peer (``best_peer_solve``,
``best_peer_frames_per_s``; its figures ``sb3_best_seconds_to_solve`` and
``sb3_best_frames_per_s``, names kept from when SB3 was the only peer) and our ratios to it,
``solve_time_vs_sb3_best`` (target <= 0.8) and ``frames_per_s_vs_sb3_best`` (target >= 1.25).
Needs the extra ``peers`` (``pip install -e '.[peers]'``: stable-baselines3, and sb3-contrib
for ``cleaner``).

``--tasks`` runs both by default. ``empty5x5`` takes up to 2 minutes a solve run (5 stacks,
plus about 10 s of start-up and warm-up a process); ``cleaner`` adds about 3 minutes for 3
seeds on 2 cores (500k frames a run at about 20k frames/s either side, plus a warm-up and
building 256 rooms a run). ``--tiny`` makes every run a few batches (``cleaner``: 64 envs,
1024 frames a batch), a smoke test that gives no figures.

``--against-tree DIR`` also runs the trainer of another copy of this project (e.g. an older
commit: ``git archive COMMIT | tar -x -C DIR``) as the stack ``this-base`` (trainer
``this-base``), right after ``this`` in each seed's order, from that tree's own
``vs_peers.py --one this``: before and after a change in one invocation, under the same
load. It is no peer; the summary gives its medians (``base``), its ratios to the fastest
peer (``base_solve_time_vs_sb3_best``, ``base_frames_per_s_vs_sb3_best``) and ours to it
(``this_vs_base``: the medians' ratios of seconds to solve and of frames/s).

Usage: ``python benchmarks/training/vs_peers.py [--tasks empty5x5 cleaner] [--seeds 0 1 2] [--tiny] [--against-tree DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)

from benchmarks.training.peer_runs import run_cleanrl, run_sb3  # noqa: E402
from benchmarks.training.peer_tasks import (BASE_STACK, STACKS, TASKS, Plan, config, plan,  # noqa: E402,F401
                                            row)
from pipeline.train import train  # noqa: E402

#: Kept for scripts that read the tasks from here (``time_shares.py``).
_config = config


def run_ours(tmp: Path, seed: int, p: Plan) -> dict:
    """This project's trainer through the main job's own ``train`` (MLflow logging included)."""
    extra = {"solve": ["train.eval_every=1", f"train.frames={p.solve_frames}"],
             "steady": ["train.eval_every=0", f"train.frames={p.steady_frames}", "tracking.run_suffix=-s"]}
    out = {}
    for mode in p.modes:
        result = train(config(tmp, seed, p.overrides + extra[mode]))
        result["tracker"].finish()
        s = result["summary"]
        out[mode] = (s["solved_at_s"], s["solved_at_frames"], s["frames"] / s["wall_s"])
    return {"trainer": "this", "env": "default", **row(out)}


def run_stack(tmp: Path, seed: int, p: Plan, stack: str) -> dict:
    """One run of ``stack`` (a name of ``STACKS``), its row with the stack's name."""
    if stack == "this":
        row = run_ours(tmp, seed, p)
    elif stack in ("cleanrl", "cleanrl-es"):
        row = run_cleanrl(tmp, seed, p, elite=stack == "cleanrl-es")
    else:
        row = run_sb3(tmp, seed, p, STACKS[stack][1])
    return {"stack": stack, **row}


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows]
    return statistics.median(values) if values and all(v is not None for v in values) else None


def summary(task: str, rows: list[dict]) -> dict:
    """Medians per stack (trainer and env), the fastest peer's, and our ratios to it.

    Peers are every stack but ours: SB3 on each of its envs and the CleanRL-style PPO with and
    without ES. ``sb3_best_seconds_to_solve`` / ``sb3_best_frames_per_s`` (names kept from when
    SB3 was the only peer) and the two ratios hold the fastest peer's figure, whichever it is;
    ``best_peer_solve`` / ``best_peer_frames_per_s`` name it, ``peers`` gives every peer's medians
    (SB3's also as ``sb3_<env>``, the others as ``<trainer>_<env>``). A task without solve runs
    (every ``seconds_to_solve`` None) has None for the solve medians, the best time and
    ``solve_time_vs_sb3_best``; frames/s count alike.
    """
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(f"{r['trainer']}/{r['env']}", []).append(r)
    base_rows = groups.pop(f"{BASE_STACK}/default", None)  # another tree of ours (--against-tree): no peer
    if "this/default" not in groups or len(groups) < 2:
        raise ValueError(f"rows: expected runs of this project's trainer and of a peer, got {sorted(groups)}")
    med = {name: {k: _median(g, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
           for name, g in groups.items()}
    ours = med.pop("this/default")
    timed = {name: m["seconds_to_solve"] for name, m in med.items() if m["seconds_to_solve"] is not None}
    rated = {name: m["frames_per_s"] for name, m in med.items() if m["frames_per_s"] is not None}
    best_solve = min(timed, key=timed.get) if timed else None
    best_rate = max(rated, key=rated.get) if rated else None
    best_time = timed[best_solve] if best_solve else None
    best_fps = rated[best_rate] if best_rate else None
    ratio: Callable[[float | None, float | None], float | None] = (
        lambda a, b: None if a is None or b is None else round(a / b, 3))
    algos = sorted({r["algo"] for r in rows if r["trainer"] == "sb3" and "algo" in r})
    out = {"bench": "vs_peers", "task": task, "seeds": len(groups["this/default"]), "this": ours,
           **{name.replace("/", "_"): m for name, m in med.items()}, "sb3_algo": "/".join(algos) or None,
           "peers": med, "best_peer_solve": best_solve, "best_peer_frames_per_s": best_rate,
           "sb3_best_seconds_to_solve": best_time, "sb3_best_frames_per_s": best_fps,
           "solve_time_vs_sb3_best": ratio(ours["seconds_to_solve"], best_time),
           "frames_per_s_vs_sb3_best": ratio(ours["frames_per_s"], best_fps)}
    if base_rows:
        base = {k: _median(base_rows, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
        out.update(base=base, base_solve_time_vs_sb3_best=ratio(base["seconds_to_solve"], best_time),
                   base_frames_per_s_vs_sb3_best=ratio(base["frames_per_s"], best_fps),
                   this_vs_base={"seconds_to_solve": ratio(ours["seconds_to_solve"], base["seconds_to_solve"]),
                                 "frames_per_s": ratio(ours["frames_per_s"], base["frames_per_s"])})
    return out


def warm_up(tmp: Path, p: Plan, stack: str) -> None:
    """Compile the numba kernels and load every module before anything is timed: one batch a mode."""
    batch = int(_config(tmp, 0, p.overrides).algo.config.frames_per_batch)
    run_stack(tmp, 0, Plan(p.task, p.overrides, batch, batch), stack)


def _peers_missing(tasks: list[str]) -> str | None:
    """What of the extra ``peers`` the tasks need and is not installed (None: all there)."""
    needed = ["stable_baselines3"] + (["sb3_contrib"] if any(TASKS[t].masked for t in tasks) else [])
    for module in needed:
        try:
            __import__(module)
        except ImportError:
            return module.replace("_", "-")
    return None


def _script_in(tree: Path) -> Path:
    """``vs_peers.py`` in another copy of the project: ``benchmarks/training/`` since the regrouping,
    ``benchmarks/`` before it."""
    for script in (tree / "benchmarks" / "training" / "vs_peers.py", tree / "benchmarks" / "vs_peers.py"):
        if script.exists():
            return script
    raise FileNotFoundError(f"--against-tree: expected benchmarks/training/vs_peers.py in {tree}, got neither it "
                            "nor benchmarks/vs_peers.py")


def _one_run(tmp: Path, task: str, stack: str, seed: int, tiny: bool, tree: Path | None = None) -> dict:
    """``stack``'s run on ``task`` in a fresh process (``--one``): warmed up there, then timed.
    ``BASE_STACK`` is ``this`` from the project copy at ``tree``, run by that copy's own script."""
    script = Path(__file__).resolve() if stack != BASE_STACK else _script_in(tree)
    cmd = [sys.executable, str(script), "--one", "this" if stack == BASE_STACK else stack, "--tasks", task,
           "--seeds", str(seed), "--tmp", str(tmp), *(["--tiny"] if tiny else [])]
    env = None if stack != BASE_STACK else {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(tree), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=None if stack != BASE_STACK else tree)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"vs_peers: the {stack} run of {task}, seed {seed}, failed (exit {proc.returncode}):\n"
                           f"{proc.stderr[-3000:]}")
    row = json.loads(lines[-1])
    return {**row, "stack": BASE_STACK, "trainer": BASE_STACK} if stack == BASE_STACK else row


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--tiny", action="store_true", help="a few batches per run (a smoke test, no figures)")
    parser.add_argument("--against-tree", type=Path, default=None,
                        help="another copy of this project whose trainer runs too, as the stack this-base")
    parser.add_argument("--one", choices=list(STACKS), help=argparse.SUPPRESS)  # a child's one run
    parser.add_argument("--tmp", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    missing = _peers_missing(args.tasks)
    if missing is not None:
        parser.exit(2, f"vs_peers: expected {missing}, got none: pip install -e '.[peers]'\n")
    if args.one is not None:  # the child: one task, one seed, one stack
        tmp, p = Path(args.tmp), plan(TASKS[args.tasks[0]], args.tiny)
        warm_up(tmp, p, args.one)
        print(json.dumps(run_stack(tmp, args.seeds[0], p, args.one)), flush=True)
        return
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for task in args.tasks:
            stacks = list(TASKS[task].stacks)
            if args.against_tree is not None:
                stacks.insert(1, BASE_STACK)
            rows = []
            for seed in args.seeds:
                for stack in stacks if seed % 2 == 0 else stacks[::-1]:
                    row = {"bench": "vs_peers", "task": task, "seed": seed,
                           **_one_run(tmp, task, stack, seed, args.tiny, args.against_tree)}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
            print(json.dumps(summary(task, rows)), flush=True)


if __name__ == "__main__":
    main()
