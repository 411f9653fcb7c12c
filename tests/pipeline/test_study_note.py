"""The study parent's description: results table, ranking, ties, trials that could not be scored."""

from __future__ import annotations

import optuna

from pipeline.study.note import study_note
from pipeline.study.summary import counts
from studies.ablation import AblationStudy
from pipeline.study.definition import best_trials
from studies.shaping import ShapingStudy

FLOAT = optuna.distributions.FloatDistribution(1.0, 3.0)


def trial(value: float | None, label: str, row: dict, state=optuna.trial.TrialState.COMPLETE, **params):
    dists = {k: FLOAT if isinstance(v, float) else optuna.distributions.CategoricalDistribution([v])
             for k, v in params.items()}
    return optuna.trial.create_trial(state=state, value=value, params=params, distributions=dists,
                                     user_attrs={"label": label, "row": {**row, "objective": value}})


def test_study_note__tied_trials_are_reported_as_a_tie_not_a_best():
    study = optuna.create_study(study_name="shaping")
    row = {"frames_to_solve": None, "solved": "0/1", "zeroshot_coverage": 0.25, "zeroshot_distance_m": 19699.57209735}
    for r in (1.5, 2.43, 2.9):
        study.add_trial(trial(1.75048828125, f"shaping-R{r:.3g}-s0", row, **{"shaping.base": r}))
    study.add_trial(trial(None, "shaping-R1.2-s0", {}, state=optuna.trial.TrialState.RUNNING, **{"shaping.base": 1.2}))
    assert len(best_trials(study)) == 3
    note = study_note(study, ShapingStudy(), "living20", counts(study), ("#/compare-runs?runs=x", 3), ["figures/a.png"])
    assert "## study=shaping: 4 trials (3 complete, 1 running, 0 failed, 0 pruned, 0 waiting)" in note
    assert "| shaping-R2.43-s0 | COMPLETE | 1.7505 | - | 0/1 | 0.250 | 19,699.6 |" in note  # rounded for reading
    assert "| shaping-R1.2-s0 | RUNNING | - | - | - | - | - |" in note
    assert "**A tie:** 3 trials share the best objective 1.7505 (shaping-R1.5-s0, shaping-R2.43-s0, shaping-R2.9-s0)" \
        in note and "**Best:**" not in note
    assert "[Compare the study's 3 training runs](#/compare-runs?runs=x)" in note and "`figures/a.png`" in note


def test_study_note__a_variant_whose_zero_shot_did_not_run_shows_not_run_and_is_left_out_of_the_ranking():
    study = optuna.create_study(study_name="ablation")
    not_run = "not run: the original input is sized by empty5x5, so its policy cannot read living20"
    study.add_trial(trial(0.5, "ablation-original-s0", {"frames_to_solve": 4096.0, "solved": "1/1",
                                                          "zeroshot_coverage": "not run",
                                                          "zeroshot_distance_m": "not run", "not_run": not_run},
                          variant="original", seed=0))
    study.add_trial(trial(0.9, "ablation-all-s0", {"frames_to_solve": 8192.0, "solved": "1/1",
                                                     "zeroshot_coverage": 0.95, "zeroshot_distance_m": 210.0},
                          variant="all", seed=0))
    note = study_note(study, AblationStudy(), "living20", counts(study), None, [])
    assert "| ablation-original-s0 | COMPLETE | 0.5000 | 4,096 | 1/1 | not run | not run |" in note
    assert "**Best:** ablation-all-s0 (objective 0.9000)" in note  # not original, whose objective lacks a part
    assert f"Not ranked: ablation-original-s0 (zero-shot {not_run})" in note
    assert [t.number for t in best_trials(study)] == [1]
