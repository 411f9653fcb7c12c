"""A study's answer on its parent run's page: the description (``mlflow.note.content``).

Markdown, in this order: what the study is and how many trials are in each state; **the
answer**: each ranking of :meth:`~pipeline.study.definition.StudyDefinition.rankings`, its
verdict first (best, a tie, or no clear winner: the first lines, so the collapsed
description shows it), then its table (what the study varies, its median or mean over the
seeds, the range, every seed's value), what could not be ranked and why, and which trial
Optuna calls best (one trial, said as such); then the objective and the results table
(one row per trial, named by what varies, with its objective and the paper's quantities:
frames to solve, solved seeds, zero-shot coverage and distance); a link to the compare view
of the study's training runs; the figures among the parent's artefacts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import optuna

from pipeline.study.definition import StudyDefinition, objective_of, pruned_step, trial_name
from pipeline.study.ranking import Ranking

COLUMNS = (("objective", "objective"), ("frames_to_solve", "frames to solve"), ("solved", "solved seeds"),
           ("zeroshot_coverage", "zero-shot coverage"), ("zeroshot_distance_m", "zero-shot distance m"))
#: The results table's length at most (an MLflow tag holds 8000 characters; the answer comes first).
MAX_TABLE_CHARS = 3500


#: Decimals of a column (objectives differ in the third decimal; distances need none past 0.1 m).
DECIMALS = {"objective": 4, "zeroshot_coverage": 3, "zeroshot_distance_m": 1, "frames_to_solve": 0}


def cell(value: Any, decimals: int | None = None) -> str:
    """A number rounded for reading (``decimals``, else 3 significant digits); ``None``/NaN as ``-``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if decimals is not None:
        return f"{value:,.{decimals}f}"
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def markdown_rows(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *("| " + " | ".join(r) + " |" for r in rows)]


def results_table(trials: Sequence[optuna.trial.FrozenTrial], zero_map: str | None) -> list[str]:
    """The Markdown table: one row per trial (retries included), in trial order."""
    head = ["trial", "state", *[(f"{label} ({zero_map})" if key.startswith("zeroshot") and zero_map else label)
                                for key, label in COLUMNS]]
    rows = []
    for t in trials:
        row: Mapping[str, Any] = t.user_attrs.get("row", {})
        name = trial_name(t) + (f" (retry of {t.system_attrs['failed_trial']})" if "failed_trial" in t.system_attrs
                                else "")
        values = [row.get(key, objective_of(t) if key == "objective" else None) for key, _ in COLUMNS]
        step = pruned_step(t)
        state = t.state.name + ("" if step is None else f" at step {step:,}")
        rows.append([name, state, *[cell(v, DECIMALS.get(key)) for (key, _), v in zip(COLUMNS, values)]])
    return markdown_rows(head, rows)


def answer(rankings: Sequence[Ranking], optuna_best: str | None) -> list[str]:
    """The answer's Markdown: each ranking's title, verdict and table, what is not ranked, Optuna's best."""
    if not rankings or not any(r.entries for r in rankings):
        return ["**No trial finished with a score yet.**", ""]
    lines = []
    for r in rankings:
        lines += [f"**{r.sentence}**", "", f"{r.title[0].upper()}{r.title[1:]}:", "", *markdown_rows(r.head, r.rows()),
                  ""]
        if r.apart:
            lines += ["Not ranked: " + "; ".join(f"{name} ({why})" for name, why in r.apart) + ".", ""]
    if optuna_best:
        lines += [f"Optuna's best trial (one trial, not the answer above; optuna-dashboard shows it): {optuna_best}.",
                  ""]
    return lines


def study_note(study: optuna.Study, definition: StudyDefinition, zero_map: str | None, counts: Mapping[str, int],
               compare: tuple[str, int] | None, figures: Sequence[str], rankings: Sequence[Ranking] = (),
               optuna_best: str | None = None) -> str:
    """The parent run's description (Markdown).

    Args:
        study: the Optuna study (its trials' ``row`` and ``label`` attributes).
        definition: the study's definition (its objective's wording).
        zero_map: the zero-shot map (column titles), if any.
        counts: trials per state (``trials``, ``complete``, ``running``, ``failed``, ...).
        compare: the compare view's link and how many training runs it shows.
        figures: artefact paths of the figures and tables.
        rankings: the study's answer (:meth:`StudyDefinition.rankings`).
        optuna_best: Optuna's best trial, in words.
    """
    name = study.study_name
    states = ", ".join(f"{counts[k]} {k}" for k in ("complete", "running", "failed", "pruned", "waiting"))
    trials = study.get_trials(deepcopy=False)
    table = results_table(trials, zero_map)
    while len("\n".join(table)) > MAX_TABLE_CHARS:  # an MLflow tag holds 8000 characters
        table = table[:-1]
    if len(table) - 2 < len(trials):
        table.append(f"\n(the first {len(table) - 2} of {len(trials)} trials: all are in `trials.csv`)")
    lines = [f"## study={name}: {counts['trials']} trials ({states})", "", *answer(rankings, optuna_best),
             "### Trials", "", f"Objective (Optuna's, per trial): {definition.objective_text}.", "", *table, ""]
    if compare is not None:
        lines += [f"[Compare the study's {compare[1]} training runs]({compare[0]}) (their params and metrics side "
                  "by side).", ""]
    if figures:
        lines.append("Figures (artefacts of this run): " + ", ".join(f"`{f}`" for f in figures) + ".")
    return "\n".join(lines) + "\n"
