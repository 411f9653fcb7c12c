"""``benchmarks/training/vs_peers.py``: tiny runs through its command line (slow; need the extra ``peers``), its summary."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.training import vs_peers

ROOT = Path(__file__).resolve().parents[2]


def _tiny_run(tmp_path: Path, task: str) -> list[dict]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "training" / "vs_peers.py"), "--tiny", "--seeds", "0",
                           "--tasks", task], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


@pytest.mark.slow
def test_vs_peers__tiny_run_prints_a_row_per_trainer_and_the_ratios(tmp_path):
    pytest.importorskip("stable_baselines3")
    rows = _tiny_run(tmp_path, "empty5x5")
    runs = [r for r in rows if "trainer" in r]
    # Seed 0 runs the stacks in order, each in its own process.
    assert [(r["stack"], r["trainer"], r["env"]) for r in runs] == [
        ("this", "this", "default"), ("sb3", "sb3", "transforms"), ("sb3-numba", "sb3", "numba"),
        ("cleanrl", "cleanrl", "numba"), ("cleanrl-es", "cleanrl-es", "numba")]
    assert all(r["frames_per_s"] > 0 for r in runs)
    summary = rows[-1]
    assert summary["bench"] == "vs_peers" and summary["task"] == "empty5x5"
    # The ratios hold the fastest peer, whichever it is; the adapter peer keeps its row.
    fastest = max((r for r in runs if r["trainer"] != "this"), key=lambda r: r["frames_per_s"])
    assert summary["sb3_best_frames_per_s"] == fastest["frames_per_s"]
    assert summary["best_peer_frames_per_s"] == f"{fastest['trainer']}/{fastest['env']}"
    assert summary["frames_per_s_vs_sb3_best"] == pytest.approx(
        summary["this"]["frames_per_s"] / summary["sb3_best_frames_per_s"], rel=1e-2)
    assert {"solve_time_vs_sb3_best", "sb3_best_seconds_to_solve", "best_peer_solve"} <= set(summary)
    assert {"sb3_transforms", "sb3_numba", "cleanrl_numba", "cleanrl-es_numba"} <= set(summary)
    assert set(summary["peers"]) == {"sb3/transforms", "sb3/numba", "cleanrl/numba", "cleanrl-es/numba"}


@pytest.mark.slow
def test_vs_peers__tiny_cleaner_run_gives_frames_per_s_against_maskable_ppo(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    rows = _tiny_run(tmp_path, "cleaner")
    runs = [r for r in rows if "trainer" in r]
    assert [(r["stack"], r["trainer"], r["env"]) for r in runs] == [("this", "this", "default"),
                                                                   ("sb3", "sb3", "transforms")]
    assert runs[1]["algo"] == "MaskablePPO"
    for r in runs:
        assert r["task"] == "cleaner" and r["frames_per_s"] > 0
        assert r["solved"] is None and r["seconds_to_solve"] is None and r["frames_to_solve"] is None
    summary = rows[-1]
    assert summary["task"] == "cleaner" and summary["sb3_algo"] == "MaskablePPO"
    assert summary["solve_time_vs_sb3_best"] is None and summary["sb3_best_seconds_to_solve"] is None
    assert summary["sb3_best_frames_per_s"] == runs[1]["frames_per_s"]
    assert summary["frames_per_s_vs_sb3_best"] == pytest.approx(runs[0]["frames_per_s"] / runs[1]["frames_per_s"],
                                                                rel=1e-2)


def test_vs_peers__summary_of_a_task_without_solve_runs_gives_frames_per_s_alone():
    vp = vs_peers
    rows = [{"trainer": "this", "env": "default", "seconds_to_solve": None, "frames_to_solve": None,
             "frames_per_s": fps} for fps in (300.0, 100.0, 200.0)]
    rows += [{"trainer": "sb3", "env": "transforms", "algo": "MaskablePPO", "seconds_to_solve": None,
              "frames_to_solve": None, "frames_per_s": fps} for fps in (80.0, 100.0, 120.0)]
    s = vp.summary("cleaner", rows)
    assert s["seeds"] == 3 and s["this"] == {"seconds_to_solve": None, "frames_to_solve": None, "frames_per_s": 200.0}
    assert s["sb3_best_frames_per_s"] == 100.0 and s["frames_per_s_vs_sb3_best"] == 2.0
    assert s["sb3_best_seconds_to_solve"] is None and s["solve_time_vs_sb3_best"] is None
    assert s["sb3_algo"] == "MaskablePPO"
    assert s["best_peer_frames_per_s"] == "sb3/transforms" and s["best_peer_solve"] is None
    with pytest.raises(ValueError, match="expected runs"):
        vp.summary("cleaner", rows[:3])


def test_vs_peers__summary_holds_the_fastest_peer_not_sb3_alone():
    vp = vs_peers

    def rows(trainer, env, times, fps):
        return [{"trainer": trainer, "env": env, "algo": "PPO", "seconds_to_solve": t, "frames_to_solve": 1000,
                 "frames_per_s": f} for t, f in zip(times, fps)]

    s = vp.summary("empty5x5", rows("this", "default", (2.0, 1.8, 1.6), (60.0, 63.0, 66.0))
                   + rows("sb3", "transforms", (1.9, 1.85, 1.8), (80.0, 82.0, 84.0))
                   + rows("sb3", "numba", (1.0, 1.04, 1.1), (100.0, 110.0, 120.0))
                   + rows("cleanrl", "numba", (0.7, 0.76, 0.8), (190.0, 196.0, 200.0))
                   + rows("cleanrl-es", "numba", (0.9, 0.95, 1.0), (180.0, 189.0, 195.0)))
    assert s["best_peer_solve"] == "cleanrl/numba" and s["sb3_best_seconds_to_solve"] == 0.76
    assert s["best_peer_frames_per_s"] == "cleanrl/numba" and s["sb3_best_frames_per_s"] == 196.0
    assert s["solve_time_vs_sb3_best"] == round(1.8 / 0.76, 3)
    assert s["frames_per_s_vs_sb3_best"] == round(63.0 / 196.0, 3)
    assert s["sb3_transforms"]["frames_per_s"] == 82.0 and s["sb3_numba"]["seconds_to_solve"] == 1.04
    assert s["sb3_algo"] == "PPO" and s["peers"]["cleanrl-es/numba"]["frames_per_s"] == 189.0


def test_vs_peers__tiny_cleaner_is_a_few_small_batches_of_the_recipe_without_warm_start():
    vp = vs_peers
    task = vp.TASKS["cleaner"]
    assert task.target_steps is None and task.masked
    cfg = vp._config(Path("/nonexistent"), 0, vp.plan(task, tiny=True).overrides)
    assert cfg.variant.name == "cleaner" and cfg.train.warm_start is None and cfg.algo.config.critic_warmup == 0
    assert cfg.algo.config.networks._target_.endswith("ScorerNetworks")
    assert vp.plan(task, tiny=True).steady_frames // cfg.algo.config.frames_per_batch == 3
    assert vp.plan(task, tiny=True).modes == ("steady",) and vp.plan(vp.TASKS["empty5x5"], False).modes == (
        "solve", "steady")
    assert task.stacks == ("this", "sb3")  # the peers' numba env is variant=all on one map
    assert set(vp.TASKS["empty5x5"].stacks) == set(vp.STACKS) and vp.TASKS["empty5x5"].stacks[0] == "this"
    # The solve target reaches both trainers' config from the task's one number.
    five = vp._config(Path("/nonexistent"), 0, vp.plan(vp.TASKS["empty5x5"], tiny=False).overrides)
    assert five.train.target_steps == vp.TASKS["empty5x5"].target_steps == 26
    assert cfg.train.target_steps is None


def test_vs_peers__summary_keeps_the_other_tree_out_of_the_peers_and_compares_ours_to_it():
    vp = vs_peers

    def rows(trainer, env, times, fps):
        return [{"trainer": trainer, "env": env, "seconds_to_solve": t, "frames_to_solve": 1000,
                 "frames_per_s": f} for t, f in zip(times, fps)]

    s = vp.summary("empty5x5", rows("this", "default", (1.0, 1.2, 1.4), (90.0, 100.0, 110.0))
                   + rows(vp.BASE_STACK, "default", (2.0, 2.4, 2.8), (40.0, 50.0, 60.0))
                   + rows("cleanrl-es", "numba", (0.5, 0.6, 0.7), (190.0, 200.0, 210.0)))
    # The slower copy of ours is neither the fastest peer nor a peer at all.
    assert set(s["peers"]) == {"cleanrl-es/numba"} and s["sb3_best_frames_per_s"] == 200.0
    assert s["base"] == {"seconds_to_solve": 2.4, "frames_to_solve": 1000, "frames_per_s": 50.0}
    assert s["this_vs_base"] == {"seconds_to_solve": 0.5, "frames_per_s": 2.0}
    assert s["base_frames_per_s_vs_sb3_best"] == 0.25 and s["frames_per_s_vs_sb3_best"] == 0.5
    assert s["base_solve_time_vs_sb3_best"] == 4.0 and s["solve_time_vs_sb3_best"] == 2.0
