"""Tiny versions of the paper's experiments as studies, end to end: trials, figures, tables."""

from __future__ import annotations

import optuna
import pytest
from mlflow.tracking import MlflowClient

from pipeline.settings.errors import ConfigError
from studies.sizes import empty_room

COMPLETE = optuna.trial.TrialState.COMPLETE


def parent_artefacts(tmp_path, doc) -> set[str]:
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    return {a.path for a in client.list_artifacts(doc["parent_run_id"], "figures")}


def test_ablation__variants_grid_draws_figs_9_10_11_and_reruns_nothing(run_study, tmp_path):
    extra = {"study.variants": "[original,all]", "study.seeds": "[0]", "study.zero_shot_map": "empty5x5",
             "study.zero_shot_episodes": "1", "eval.max_steps": "null"}  # the study's own zero-shot cap
    doc, study = run_study("ablation", **extra)
    assert sorted(t.params["variant"] for t in study.trials) == ["all", "original"]
    assert all(t.state == COMPLETE and t.user_attrs["seed_record"]["curve"] for t in study.trials)
    assert {"figures/fig9_steps.png", "figures/fig10_tiles_left.png", "figures/fig11_paths.png",
            "figures/ablation.md"} <= parent_artefacts(tmp_path, doc)
    table = (tmp_path / "run" / "ablation.md").read_text()
    assert "| original |" in table and "| all |" in table
    # The answer is per variant (frames to solve: every variant has it), stored with the study.
    assert study.user_attrs["answer"] == doc["answer"] == doc["rankings"][0]["sentence"]
    assert {e["name"] for e in doc["rankings"][0]["entries"]} == {"original", "all"}
    assert doc["rankings"][1]["quantity"] == "zero-shot tiles left on empty5x5"  # Fig. 10, a ranking of its own
    # Zero-shot episodes end at study.zero_shot_steps_per_tile (10) steps a tile: max(env.max_steps 200, 250).
    [all_] = [t for t in study.trials if t.params["variant"] == "all"]
    assert all_.user_attrs["seed_record"]["zero_shot"]["empty5x5"]["steps"] <= 250
    doc, study = run_study("ablation", **extra)  # a finished grid: nothing runs again
    assert len(study.trials) == 2 and doc["complete"] == 2
    doc, study = run_study("ablation", **{**extra, "study.variants": "[all]"})  # a grid may shrink or grow
    assert len(study.trials) == 2
    refused = r"\(train.frames: 2048 -> 3072\); .*study.name=ablation-2 starts a new study"
    with pytest.raises(ConfigError, match=refused):
        run_study("ablation", **{**extra, "train.frames": "3072"})  # another budget: another study


@pytest.mark.slow
def test_algorithms__ppo_and_dqn_grid_draws_fig_5(run_study, tmp_path):
    doc, study = run_study("algorithms", **{"study.algos": "[ppo,dqn]", "study.seeds": "[0]", "study.frames": "8192"})
    assert sorted(t.params["algo"] for t in study.trials) == ["dqn", "ppo"]
    assert all(t.state == COMPLETE for t in study.trials)
    assert {"figures/fig5_steps.png", "figures/algorithms.md"} <= parent_artefacts(tmp_path, doc)


@pytest.mark.slow
def test_sizes__full_grid_and_tl_dnut_on_an_empty_3x3_draw_fig_6(run_study, tmp_path):
    doc, study = run_study("sizes", **{"study.variants": "[original,all]", "study.sizes": "[3]",
                                       "study.frames": "8192"})
    assert sorted(t.params["variant"] for t in study.trials) == ["all", "original"]
    assert all(t.state == COMPLETE for t in study.trials)
    assert {"figures/fig6_sizes.png", "figures/sizes.md"} <= parent_artefacts(tmp_path, doc)
    assert "3x3" in (tmp_path / "run" / "sizes.md").read_text()


def test_sizes__empty_room_file_is_an_open_square_starting_top_left(tmp_path):
    from components.env.maps.loader import load_map
    gmap = load_map(empty_room(3, tmp_path))
    assert gmap.obstacles.shape == (3, 3) and not gmap.obstacles.any() and tuple(gmap.start) == (0, 0)


@pytest.mark.slow
def test_table1__planners_and_policy_on_two_rooms_beside_the_papers_numbers(run_study, tmp_path):
    doc, study = run_study("table1", **{"study.maps": "[living20,corridor4x30]", "study.planners": "[zigzag]",
                                        "study.episodes": "1", "eval.max_steps": "400"})
    assert all(t.state == COMPLETE for t in study.trials)
    assert set(study.trials[0].user_attrs["planners"]) == {"policy", "zigzag"}
    table = (tmp_path / "run" / "table1.md").read_text()
    assert "| living20 | zigzag |" in table and "201.0" in table  # the paper's Zigzag distance beside ours
    assert {"figures/table1.md", "figures/table1_distance.png"} <= parent_artefacts(tmp_path, doc)


def test_shaping__a_suite_zero_shot_map_writes_its_first_rooms_as_text_maps(tmp_path):
    from components.env.maps.loader import load_map
    from components.env.maps.suites import suite_rooms
    from studies.shaping import zero_shot_maps

    paths = zero_shot_maps("suite:dev", 2, tmp_path / "rooms")
    rooms = suite_rooms("dev")[:2]
    assert len(paths) == 2
    for path, room in zip(paths, rooms):
        loaded = load_map(path)
        assert (loaded.obstacles == room.obstacles).all() and loaded.start == room.start
    assert zero_shot_maps("living20", 3, tmp_path) == ["living20"]
    assert zero_shot_maps(None, 3, tmp_path) == []


def test_algorithms__first_solve_is_the_first_check_that_cleaned_all_within_the_target():
    from components.training.reports.solved import first_solve

    checks = [[100, None, 0.5], [200, 30.0, 1.0], [300, 25.0, 0.9], [400, 25.5, 1.0], [500, 20.0, 1.0]]
    assert first_solve(checks, 26) == 400
    assert first_solve(checks, 19) is None
    assert first_solve([], 26) is None
