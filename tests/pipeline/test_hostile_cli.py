"""Issue 29's hostile inputs through the real command line and the real MLflow store: each is
one line and exit status 2 before any work (no run, no checkpoint, no Optuna table), or the
documented behaviour."""

from __future__ import annotations

import json
import os
import sqlite3
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from cli_inprocess import assert_one_line_error, run_cli
from test_reliability_cli import runs, tiny

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
EVALUATE = ["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[zigzag]", "eval.pictures=false"]


def tables(path: Path) -> set[str]:
    with sqlite3.connect(path) as db:
        return {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}


def _bad_trainer(folder: Path) -> Path:
    path = folder / "trainer5.pt"  # the right format tag and algo, no weights
    torch.save({"format": "cleaning-robot-checkpoint/1", "algo": "ppo", "trainer": 5}, path)
    return path


BAD = [
    (["seed=1180591620717411303424"], "seed: expected an integer >= 0 and below 2**32"),
    ([*EVALUATE, "seed=1180591620717411303424"], "seed: expected an integer >= 0 and below 2**32"),
    (["train.init_from=TRAINER5"], "train.init_from: expected a training checkpoint holding the trainer's weights, "
                                   "got trainer=int"),
    (["tracking.uri=sqlite:///:memory:"], "an in-memory SQLite store loses every run when the process ends; name a "
                                          "file such as sqlite:///mlflow.db)"),
    ([*EVALUATE, "tracking.uri=sqlite:///:memory:"], "an in-memory SQLite store loses every run"),
    (["train.frames=1000"], "train.frames: expected at least one batch of algo.config.frames_per_batch (1024) "
                            "frames, got 1000"),
    # A folder is refused, and the message no longer lists it as allowed.
    (["tracking.uri=FOLDER"], "tracking.uri: expected an MLflow store such as 'sqlite:///mlflow.db' (a SQLite "
                              "file) or an http(s):// server, got"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a)[:60] for a, _ in BAD])
def test_cli__hostile_input_is_one_line_exit_2_before_any_run(tmp_path, args, message):
    (tmp_path / "folder").mkdir()
    swaps = {"TRAINER5": str(_bad_trainer(tmp_path)), "FOLDER": str(tmp_path / "folder")}
    for old, new in swaps.items():
        args = [a.replace(old, new) for a in args]
    line = assert_one_line_error(*run_cli(tiny(tmp_path) + args, tmp_path), message)
    assert "a folder or" not in line
    assert not (tmp_path / "ckpt").exists() and runs(tmp_path) == []


def _leaves(node: DictConfig, prefix: str = ""):
    for key in node:
        value = node[key]
        if isinstance(value, DictConfig):
            yield from _leaves(value, f"{prefix}{key}.")
        elif isinstance(value, bool) and not str(key).startswith("_"):
            yield f"{prefix}{key}"


def _bool_keys() -> dict[str, tuple[str, ...]]:
    """Every key whose value is ``true`` or ``false`` in a composed config, with the group options
    that bring it (a study's or an algorithm's own keys): key -> extra overrides."""
    keys: dict[str, tuple[str, ...]] = {}
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        for group in ("study", "algo", "variant", "task"):
            for option in sorted(p.stem for p in (CONF / group).glob("[!_]*.yaml")):
                for key in _leaves(compose("config", overrides=[f"{group}={option}"])):
                    keys.setdefault(key, (f"{group}={option}",) if group in ("study", "algo") else ())
        for experiment in sorted(p.stem for p in (CONF / "experiment").glob("*.yaml")):
            for key in _leaves(compose("config", overrides=[f"+experiment={experiment}"])):
                keys.setdefault(key, ())
    return dict(sorted(keys.items()))


BOOL_KEYS = _bool_keys()


def test_bool_keys__the_list_holds_the_keys_the_issue_found():
    assert {"env.block_corner_cutting", "train.resume", "planners.tour.disk_cache", "study.paper_first",
            "algo.config.dueling"} <= set(BOOL_KEYS)


@pytest.mark.parametrize("key, word", [(k, ("no", "off", "yes")[i % 3]) for i, k in enumerate(BOOL_KEYS)],
                         ids=list(BOOL_KEYS))
def test_cli__every_boolean_key_refuses_no_off_and_yes(tmp_path, key, word):
    # bool("no") is True: such words are refused, never guessed, before any run or study exists.
    group = [g for g in BOOL_KEYS[key] if g not in ("study=none", "algo=ppo")]
    study = [f"study.storage=sqlite:///{tmp_path}/optuna.db"] if any(g.startswith("study=") for g in group) else []
    code, err = run_cli(tiny(tmp_path) + group + study + [f"{key}={word}"], tmp_path)
    assert_one_line_error(code, err, f"{key}: expected true or false, got '{word}'")
    assert runs(tmp_path) == [] and not (tmp_path / "optuna.db").exists()


def test_cli__study_storage_in_the_mlflow_store_is_refused_and_writes_no_optuna_table(tmp_path):
    assert run_cli([*EVALUATE, f"hydra.run.dir={tmp_path / 'e'}", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"],
                   tmp_path)[0] == 0
    before = tables(tmp_path / "mlflow.db")
    os.symlink(tmp_path / "mlflow.db", tmp_path / "alias.db")
    for storage in (f"sqlite:///{tmp_path}/mlflow.db", "sqlite:///mlflow.db", f"sqlite:///{tmp_path}/x/../mlflow.db",
                    f"sqlite:///{tmp_path}/alias.db"):
        args = ["study=shaping", "study.n_trials=1", f"study.storage={storage}",
                f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"hydra.run.dir={tmp_path / 'run'}"]
        assert_one_line_error(*run_cli(args, tmp_path), "study.storage: expected a database of its own, got the "
                                                        "MLflow store")
    # Another store of MLflow's (not the tracking.uri) is refused the same way.
    args = ["study=shaping", "study.n_trials=1", f"study.storage=sqlite:///{tmp_path}/mlflow.db",
            f"tracking.uri=sqlite:///{tmp_path}/other.db", f"hydra.run.dir={tmp_path / 'run'}"]
    assert_one_line_error(*run_cli(args, tmp_path), "or a file holding MLflow's tables")
    assert tables(tmp_path / "mlflow.db") == before and not {"studies", "trials"} & before


def test_cli__an_optuna_storage_as_tracking_uri_is_refused_and_gets_no_mlflow_table(tmp_path):
    import optuna

    storage = f"sqlite:///{tmp_path}/optuna.db"
    optuna.create_study(study_name="s", storage=storage)
    before = tables(tmp_path / "optuna.db")
    code, err = run_cli(tiny(tmp_path, **{"tracking.uri": storage}), tmp_path)
    assert_one_line_error(code, err, "is an Optuna storage (study.storage), not an MLflow store")
    assert tables(tmp_path / "optuna.db") == before and "experiments" not in before


def test_cli__a_budget_between_batches_ends_with_the_batch_that_reaches_it(tmp_path):
    # 1500 frames in batches of 1024: the second batch is played whole, 2048 frames in all, and said once.
    code, err = run_cli(tiny(tmp_path, **{"train.frames": "1500"}), tmp_path)
    assert code == 0, err[-2000:]
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["train"]["frames"] == 2048 and doc["train"]["iterations"] == 2
    log = "".join(p.read_text() for p in (tmp_path / "run").glob("*.log"))
    assert log.count("train.frames=1500 is not a whole number of batches of 1024 frames: training ends after "
                     "batch 2, at 2048 frames (a batch is never cut short)") == 1
    [run] = runs(tmp_path)
    assert run.info.status == "FINISHED" and run.data.params["train.frames"] == "1500"



def test_cli__plan_from_a_pocket_says_what_its_coverage_counts(tmp_path, capsys):
    (tmp_path / "pocket.txt").write_text(".#....\n##....\n......\n")
    code, err = run_cli(["task=plan", f"env.map={tmp_path / 'pocket.txt'}", "env.start=[0,0]", "plan.planner=zigzag",
                         f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    assert code == 0, err[-2000:]
    assert "coverage 100.0% of the 1 tile the start (0, 0) reaches (6.7% of the 15 free tiles)" in \
        capsys.readouterr().out


def test_tracked_run__a_reattached_run_without_metrics_keeps_its_first_params(tmp_path):
    # A run stopped before its first metric flush, resumed with another train.max_seconds: MLflow
    # refused the changed value ("Changing param values is not allowed") and the resume failed.
    from mlflow.tracking import MlflowClient

    from components.tracking.mlflow_run import TrackedRun

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    first = TrackedRun(uri, "cleaning-robot", "r")
    first.log_params({"train": {"max_seconds": None, "frames": 10}})
    first.finish("KILLED")
    again = TrackedRun(uri, "cleaning-robot", "r", run_id=first.run_id)
    again.log_params({"train": {"max_seconds": 3, "frames": 10}, "new": 1})
    again.finish()
    assert MlflowClient(tracking_uri=uri).get_run(first.run_id).data.params == {"train.max_seconds": "None", "train.frames": "10", "new": "1"}
