"""The study parent's description: the answer per what the study varies, with its spread, then the trials."""

from __future__ import annotations

import csv
import logging
import math

import optuna
from omegaconf import OmegaConf

from pipeline.study.note import study_note
from pipeline.study.summary import counts, optuna_best, write_trials_csv
from pipeline.study.task import log_trial
from studies.ablation import AblationStudy
from studies.shaping import ShapingStudy

FLOAT = optuna.distributions.FloatDistribution(1.0, 3.0)
CFG = OmegaConf.create({"env": {"map": "generated"},
                        "study": {"variants": ["original", "no_rs", "all"], "zero_shot_map": "living20"}})


def trial(value: float | None, label: str, row: dict, state=optuna.trial.TrialState.COMPLETE, attrs=None, **params):
    dists = {k: FLOAT if isinstance(v, float) else optuna.distributions.CategoricalDistribution([v])
             for k, v in params.items()}
    return optuna.trial.create_trial(state=state, value=value, params=params, distributions=dists,
                                     user_attrs={"label": label, "row": {**row, "objective": value}, **(attrs or {})})


def seed_record(solved: int | None, coverage: float | None) -> dict:
    zero = {} if coverage is None else {"living20": {"coverage": coverage, "reachable_tiles": 341, "steps": 500.0,
                                                     "distance_m": 200.0}}
    return {"solved_at_frames": solved, "zero_shot": zero, "curve": []}


def ablation_study() -> optuna.Study:
    """The issue's ablation, by hand: original solves fastest but cannot play living20; no_rs and all tie."""
    study = optuna.create_study(study_name="ablation")
    runs = {"original": [(100_000, None), (120_000, None), (110_000, None)],
            "no_rs": [(300_000, 0.90), (None, 0.95), (280_000, 0.92)],
            "all": [(300_000, 0.99), (250_000, 0.97), (330_000, 0.98)]}
    for variant, seeds in runs.items():
        for seed, (solved, coverage) in enumerate(seeds):
            share = (solved or 4_000_001) / 4_000_000
            attrs = {"seed_record": seed_record(solved, coverage)}
            if coverage is None:
                attrs["zero_shot_note"] = "not run: the original input is sized by generated rooms"
            row = {"frames_to_solve": solved, "solved": f"{int(solved is not None)}/1",
                   "zeroshot_coverage": "not run" if coverage is None else coverage}
            study.add_trial(trial(share, f"ablation-{variant}-s{seed}", row, attrs=attrs, variant=variant, seed=seed))
    return study


def test_ablation_note__frames_to_solve_per_variant_with_the_range_and_a_verdict_first():
    study = ablation_study()
    rankings = AblationStudy().rankings(study, CFG)
    note = study_note(study, AblationStudy(), "living20", counts(study), ("#/compare-runs?runs=x", 9),
                      ["figures/fig9_steps.png"], rankings, optuna_best(study))
    solve, zero = rankings
    # Per variant, not per seed: original's median 110,000 is clear of the others' ranges.
    assert solve.sentence == ("Best: variant original has the best median frames to solve on generated (110,000); "
                              "its range over the seeds (100,000 to 120,000) is clear of every other.")
    assert "| =2 | no_rs | 300,000 | 280,000 to never | 3 | 300,000, never, 280,000 |" in note
    assert "| =2 | all | 300,000 | 250,000 to 330,000 | 3 | 300,000, 250,000, 330,000 |" in note  # a tie said
    assert zero.verdict == "best" and zero.best == ["all"] and zero.apart[0][0] == "original"
    assert "Not ranked: original (not run: the original input is sized by generated rooms)." in note
    lines = note.splitlines()
    assert lines[0] == "## study=ablation: 9 trials (9 complete, 0 running, 0 failed, 0 pruned, 0 waiting)"
    assert lines[2] == f"**{solve.sentence}**"  # the verdict is the first thing the collapsed description shows
    assert note.index(zero.sentence) < note.index("### Trials")
    assert "Optuna's best trial (one trial, not the answer above" in note and "trial 0 ablation-original-s0" in note
    assert "| ablation-original-s0 | COMPLETE | 0.0250 | 100,000 | 1/1 | not run |" in note
    assert "[Compare the study's 9 training runs](#/compare-runs?runs=x)" in note and "`figures/fig9_steps.png`" in note


def test_shaping_note__r_values_whose_seed_ranges_overlap_are_no_clear_winner():
    study = optuna.create_study(study_name="shaping")
    # The issue: R=2.43 "best" at 1.9623 against 1.9646, 1.9657, 1.9762, each seed spanning more than the gaps.
    for r, seeds in ((2.43, [1.94, 1.9846]), (1.5, [1.93, 1.9992]), (2.9, [1.95, 1.9814]), (1.2, [1.96, 1.9924])):
        study.add_trial(trial(sum(seeds) / 2, f"shaping-R{r:.3g}-s0,1", {}, attrs={"seed_objectives": seeds},
                              **{"shaping.base": r}))
    running = optuna.trial.TrialState.RUNNING
    study.add_trial(trial(None, "shaping-R1.7-s0,1", {}, state=running, **{"shaping.base": 1.7}))
    [r] = ShapingStudy().rankings(study, CFG)
    assert [e.name for e in r.entries] == ["2.43 (trial 0)", "1.5 (trial 1)", "2.9 (trial 2)", "1.2 (trial 3)"]
    assert r.verdict == "no clear winner" and r.entries[0].centre == study.best_value  # the mean: Optuna's value
    assert r.rows()[0] == ["1", "2.43 (trial 0)", "1.9623", "1.9400 to 1.9846", "2", "1.9400, 1.9846"]
    note = study_note(study, ShapingStudy(), "suite:dev", counts(study), None, [], [r], optuna_best(study))
    assert f"**{r.sentence}**" in note and "overlaps those of 1.5 (trial 1), 2.9 (trial 2), 1.2 (trial 3)" in note
    assert "| shaping-R1.7-s0,1 | RUNNING | - |" in note


def test_study_note__nothing_scored_says_so():
    study = optuna.create_study(study_name="shaping")
    note = study_note(study, ShapingStudy(), None, counts(study), None, [], [], None)
    assert "**No trial finished with a score yet.**" in note and not math.isnan(len(note))


def pruned_study() -> optuna.Study:
    """R=1.5 complete; R=2.09 pruned as Optuna stores it: its last greedy check (100 steps) kept as its value."""
    study = optuna.create_study(study_name="shaping")
    study.add_trial(trial(0.0634, "shaping-R1.5-s0,1", {}, attrs={"seed_objectives": [0.06, 0.0668]},
                          **{"shaping.base": 1.5}))
    study.add_trial(optuna.trial.create_trial(
        state=optuna.trial.TrialState.PRUNED, value=100.0, params={"shaping.base": 2.09},
        distributions={"shaping.base": FLOAT}, intermediate_values={8192: 100.0, 40960: 100.0},
        user_attrs={"label": "shaping-R2.09-s0,1"}))
    return study


def test_study_note__a_pruned_trial_shows_where_it_stopped_and_no_objective():
    study = pruned_study()
    [r] = ShapingStudy().rankings(study, CFG)
    assert [e.name for e in r.entries] == ["1.5 (trial 0)"]
    note = study_note(study, ShapingStudy(), "suite:dev", counts(study), None, [], [r], optuna_best(study))
    assert "| shaping-R2.09-s0,1 | PRUNED at step 40,960 | - | - |" in note
    assert "100.0000" not in note and "trial 0 shaping-R1.5-s0,1 (objective 0.0634)" in note


def test_study_log__a_pruned_trial_is_said_pruned_with_its_last_value_never_as_an_objective(caplog):
    study = pruned_study()
    with caplog.at_level(logging.INFO, logger="pipeline.study.task"):
        for t in study.trials:
            log_trial(study, t)
    assert [r.getMessage() for r in caplog.records if r.name == "pipeline.study.task"] == [
        "trial 0 (shaping-R1.5-s0,1) complete, objective 0.0634",
        "trial 1 (shaping-R2.09-s0,1) pruned at step 40,960 (last reported value 100, not an objective)"]


def test_trials_csv__a_pruned_trial_has_no_objective(tmp_path):
    rows = list(csv.DictReader(write_trials_csv(pruned_study(), tmp_path / "trials.csv").open()))
    assert [(r["number"], r["value"], r["state"]) for r in rows] == [("0", "0.0634", "COMPLETE"), ("1", "", "PRUNED")]
    assert rows[1]["params_shaping.base"] == "2.09"
