"""Resume is exclusive and checked, through the real command line and MLflow store: a second
process cannot resume a run another one owns, a resume with other settings or another room
under the same file name is refused naming the differences (unless train.resume_override=true),
and resuming a finished run registers no second model version."""

from __future__ import annotations

from pathlib import Path

from mlflow.tracking import MlflowClient

from cli_inprocess import assert_one_line_error, run_cli
from components.training.run_state.run_lock import RunLock
from test_reliability_cli import runs, tiny

ROOM_A = ".....\n.....\n.....\n.....\n.....\n"
ROOM_B = ".....\n.#...\n.....\n...#.\n.....\n"


def test_cli__resume_is_exclusive_and_refuses_changed_settings_or_rooms(tmp_path):
    for folder, room in (("A", ROOM_A), ("B", ROOM_B)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "room.txt").write_text(room)
    # 2048 frames learn nothing (pipeline/train/session.py says so); registered anyway to test the registry.
    args = tiny(tmp_path, **{"env.map": str(tmp_path / "A" / "room.txt"), "tracking.register_untrained": "true"})
    code, err = run_cli(args, tmp_path)
    assert code == 0, err[-2000:]
    [run] = runs(tmp_path)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    versions = lambda: client.search_model_versions(f"run_id='{run.info.run_id}'")  # noqa: E731
    assert len(versions()) == 1
    folder = Path(run.data.tags["checkpoint"]).parent

    # Another live process owns the run: one line, nothing trained or logged.
    owner = RunLock(folder)
    code, err = run_cli(args + ["train.resume=true"], tmp_path)
    owner.release()
    assert_one_line_error(code, err, f"train.resume: run 'ppo-all-room-s0' ({run.info.run_id}) is not free: process")

    # Another room under the same file name, and another R: refused, each difference named.
    changed = tiny(tmp_path, **{"env.map": str(tmp_path / "B" / "room.txt"), "shaping.base": "3.0",
                                "train.resume": "true", "tracking.register_untrained": "true"})
    code, err = run_cli(changed, tmp_path)
    line = assert_one_line_error(code, err, "train.resume: the checkpoint was trained with other settings")
    assert "shaping.base: 1.5 -> 3.0" in line and "the content of env.map=" in line
    assert "train.resume_override=true" in line

    # Allowed when asked; the finished run trains no further and registers nothing new.
    code, err = run_cli(changed + ["train.resume_override=true"], tmp_path)
    assert code == 0, err[-2000:]
    [again] = runs(tmp_path)
    assert again.info.run_id == run.info.run_id and again.info.status == "FINISHED"
    assert "shaping.base: 1.5 -> 3.0" in again.data.tags["resumed_with_changes"]
    assert len(versions()) == 1
