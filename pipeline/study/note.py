"""A study's answer on its parent run's page: the description (``mlflow.note.content``).

Markdown, in this order: what the study is and how many trials are in each state; the
results table (one row per trial, named by what varies, with its objective and the paper's
quantities: frames to solve, solved seeds, zero-shot coverage and distance); the ranking
(ties said as ties, trials that could not be scored apart); a link to the compare view of
the study's training runs; the figures among the parent's artefacts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import optuna

from pipeline.study.definition import StudyDefinition, best_trials

COLUMNS = (("objective", "objective"), ("frames_to_solve", "frames to solve"), ("solved", "solved seeds"),
           ("zeroshot_coverage", "zero-shot coverage"), ("zeroshot_distance_m", "zero-shot distance m"))
#: Rows of the ranking line at most (the table has them all), and the table's length at most.
RANKED, MAX_TABLE_CHARS = 10, 5500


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


def trial_name(t: optuna.trial.FrozenTrial) -> str:
    return str(t.user_attrs.get("label", f"trial {t.number}"))


def results_table(trials: Sequence[optuna.trial.FrozenTrial], zero_map: str | None) -> list[str]:
    """The Markdown table: one row per trial (retries included), in trial order."""
    head = ["trial", "state", *[(f"{label} ({zero_map})" if key.startswith("zeroshot") and zero_map else label)
                                for key, label in COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in trials:
        row: Mapping[str, Any] = t.user_attrs.get("row", {})
        name = trial_name(t) + (f" (retry of {t.system_attrs['failed_trial']})" if "failed_trial" in t.system_attrs
                                else "")
        values = [row.get(key, t.value if key == "objective" else None) for key, _ in COLUMNS]
        cells = [cell(v, DECIMALS.get(key)) for (key, _), v in zip(COLUMNS, values)]
        lines.append("| " + " | ".join([name, t.state.name, *cells]) + " |")
    return lines


def ranking(study: optuna.Study) -> str:
    """The ranking of the scored trials (lower objective first unless maximised), a tie said as a tie."""
    done = [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))]
    apart = [t for t in done if t.user_attrs.get("row", {}).get("not_run")]
    scored = [t for t in done if t not in apart]
    if not scored:
        return "**No trial finished with a score yet.**"
    reverse = study.direction == optuna.study.StudyDirection.MAXIMIZE
    ordered = sorted(scored, key=lambda t: t.value, reverse=reverse)
    best = best_trials(study, scored)
    if len(best) > 1:
        head = (f"**A tie:** {len(best)} trials share the best objective {cell(best[0].value, 4)} "
                f"({', '.join(trial_name(t) for t in best)}).")
    else:
        head = f"**Best:** {trial_name(best[0])} (objective {cell(best[0].value, 4)})."
    order = ", ".join(f"{i + 1}. {trial_name(t)} ({cell(t.value, 4)})" for i, t in enumerate(ordered[:RANKED]))
    text = f"{head} Ranking ({'higher' if reverse else 'lower'} is better): {order}."
    if apart:
        text += " Not ranked: " + "; ".join(f"{trial_name(t)} (zero-shot {t.user_attrs['row']['not_run']})"
                                            for t in apart) + "."
    return text


def study_note(study: optuna.Study, definition: StudyDefinition, zero_map: str | None, counts: Mapping[str, int],
               compare: tuple[str, int] | None, figures: Sequence[str]) -> str:
    """The parent run's description (Markdown).

    Args:
        study: the Optuna study (its trials' ``row`` and ``label`` attributes).
        definition: the study's definition (its objective's wording).
        zero_map: the zero-shot map (column titles), if any.
        counts: trials per state (``trials``, ``complete``, ``running``, ``failed``, ...).
        compare: the compare view's link and how many training runs it shows.
        figures: artefact paths of the figures and tables.
    """
    name = study.study_name
    states = ", ".join(f"{counts[k]} {k}" for k in ("complete", "running", "failed", "pruned", "waiting"))
    trials = study.get_trials(deepcopy=False)
    table = results_table(trials, zero_map)
    while len("\n".join(table)) > MAX_TABLE_CHARS:  # an MLflow tag holds 8000 characters
        table = table[:-1]
    if len(table) - 2 < len(trials):
        table.append(f"\n(the first {len(table) - 2} of {len(trials)} trials: all are in `trials.csv`)")
    lines = [f"## study={name}: {counts['trials']} trials ({states})", "",
             f"Objective: {definition.objective_text}.", "", *table, "", ranking(study), ""]
    if compare is not None:
        lines += [f"[Compare the study's {compare[1]} training runs]({compare[0]}) (their params and metrics side "
                  "by side).", ""]
    if figures:
        lines.append("Figures (artefacts of this run): " + ", ".join(f"`{f}`" for f in figures) + ".")
    return "\n".join(lines) + "\n"
