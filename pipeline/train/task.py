"""``task=train``: train a policy, evaluate it zero-shot, write ``results.json``, log it all to MLflow."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from components.evaluation.reports.table_i import table_markdown, write_table_i
from components.tracking.curves import learning_curves_png
from components.tracking.mlflow_run import TrackedRun
from pipeline.evaluate.zero_shot import ZeroShot, evaluate_trained
from pipeline.runs import interrupts
from pipeline.runs.ending import end_run
from pipeline.runs.outputs import output_dir
from pipeline.settings.load import Settings
from pipeline.settings.train import POLICY
from pipeline.train.model import log_policy
from pipeline.train.session import run_session

log = logging.getLogger(__name__)


def train_task(settings: Settings) -> dict[str, Any]:
    """The ``task=train`` entry: train, evaluate zero-shot, write ``results.json``, log artefacts."""
    out_dir = output_dir()
    result = run_session(settings)
    tracker, summary, trainer = result["tracker"], result["summary"], result["trainer"]
    try:
        zeroshot = evaluate_trained(settings, Path(summary["checkpoint"]), out_dir, tracker, obs_dim=trainer.obs_dim,
                                    frames=summary["frames"])
        document = {"train": summary, "evaluations": zeroshot.documents}
        if zeroshot.skipped:
            document["skipped"] = zeroshot.skipped
        (out_dir / "results.json").write_text(json.dumps(document, indent=2))
        (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(dict(settings.resolved)))
        for path, folder in _artefacts(settings, out_dir, zeroshot, tracker):
            tracker.log_artifact(path, folder)
        tracker.log_artifact(summary["checkpoint"], "checkpoint")
        describe_run(tracker, summary, zeroshot, settings)
        if _has_model(tracker):
            log.info("run %s already holds its model: nothing registered again", tracker.run_name)
        elif not summary["learned_nothing"] or settings.tracking.register_untrained:
            log_policy(settings, trainer, result["env"], tracker)
        interrupts.check()
        tracker.finish()
    except BaseException as err:
        end_run(tracker, err)
        raise
    finally:
        result["lock"].release()
    print(f"run {tracker.run_name} ({tracker.run_id}); checkpoint {summary['checkpoint']}")
    return document


def _artefacts(settings: Settings, out_dir: Path, zeroshot: ZeroShot,
               tracker: TrackedRun) -> list[tuple[Path, str | None]]:
    """Files for the run: results, config, Table I, learning curves, each map's policy pictures."""
    files: list[tuple[Path, str | None]] = [(out_dir / "results.json", None), (out_dir / "config.yaml", None)]
    if zeroshot.documents:
        files += [(f, "table_i") for f in write_table_i(zeroshot.documents[0], out_dir / "table_i")]
    curves = learning_curves_png(tracker.client, tracker.run_id, out_dir / "learning_curves.png", tracker.run_name)
    if curves is not None:
        files.append((curves, None))
    for doc in zeroshot.documents:
        stem = Path(str(doc["map"])).stem
        files += [(out_dir / stem / name, f"pictures/{stem}") for name in ("path_policy.png", "episode_policy.gif")]
    return files


def describe_run(tracker: TrackedRun, summary: dict[str, Any], zeroshot: ZeroShot, settings: Settings) -> None:
    """The run's description: whether and when it solved, Table I on its zero-shot room, the baselines."""
    lines = [solved_line(summary, settings.train.target_steps)]
    if zeroshot.documents:
        lines.append(table_markdown(zeroshot.documents[0], level=3).strip())
        lines.append(f"`{POLICY}` is this run's policy choosing its most likely move (its numbers are the run's "
                     "`zeroshot/*` metrics); `policy_sample` is the same policy sampling its moves.")
    if zeroshot.skipped:
        lines.append(zeroshot.skipped)
    if zeroshot.links:
        lines.append("Baselines: " + ", ".join(f"[{name}]({url})" for name, url in zeroshot.links.items()) + ".")
    lines.append(f"Checkpoint: `{summary['checkpoint']}`.")
    tracker.set_tags({"mlflow.note.content": "\n\n".join(lines)})


def solved_line(summary: dict[str, Any], target_steps: float | None) -> str:
    """Whether the run solved its training rooms and when (:mod:`components.training.reports.solved`)."""
    what = "cleaned every training room" + (f" within {target_steps:g} steps" if target_steps is not None else "")
    frames = summary["solved_at_frames"]
    if frames is None:
        return f"**Not solved** in {summary['frames']:,} frames: no greedy check {what}."
    return (f"**Solved** at {frames:,} frames ({summary['solved_at_s']:.0f} s): the first greedy check that {what}; "
            f"it trained {summary['frames']:,} frames in all.")


def _has_model(tracker: TrackedRun) -> bool:
    """Whether the run logged its model already (a resumed finished run): its tag, or a registered version."""
    if "model_name" in tracker.client.get_run(tracker.run_id).data.tags:
        return True
    return bool(tracker.client.search_model_versions(f"run_id='{tracker.run_id}'", max_results=1))
