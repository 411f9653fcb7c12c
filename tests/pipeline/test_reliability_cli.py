"""Bad input through the real command line: one line, exit status 2, nothing half written;
and a finished run that is resumed trains no further and logs nothing twice."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch
from mlflow.tracking import MlflowClient

from cli_inprocess import assert_one_line_error, run_cli
from components.training.run_state.checkpoint import load_checkpoint, previous_path

RUN = "ppo-all-empty5x5-s0"


def tiny(tmp: Path, **extra: str) -> list[str]:
    args = {  # the empty room, a fixed start and a frame budget, whatever the defaults are
        "env.map": "empty5x5", "env.start": "fixed", "train.episodes": "null", "train.eval_policies": "[policy]",
        "env.n_envs": "8", "env.max_steps": "60", "train.frames": "2048", "algo.config.frames_per_batch": "1024",
        "train.eval_maps": "[empty5x5]", "train.eval_planners": "[zigzag]", "train.eval_every": "1",
        "train.eval_episodes": "1", "train.progress": "false", "train.target_steps": "null",
        "tracking.uri": f"sqlite:///{tmp}/mlflow.db", "train.checkpoint_dir": str(tmp / "ckpt"),
        "hydra.run.dir": str(tmp / "run"), "eval.pictures": "false",
        "eval.max_steps": "100",  # zero-shot episodes of an untrained policy end here, not at the room's cap
    }
    args.update(extra)
    return [f"{k}={v}" for k, v in args.items()]


def runs(tmp: Path) -> list:
    if not (tmp / "mlflow.db").exists():
        return []
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    experiment = client.get_experiment_by_name("cleaning-robot")
    return client.search_runs([experiment.experiment_id]) if experiment else []


@pytest.fixture(scope="module")
def corrupt(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bad") / "corrupt.pt"
    path.write_bytes(bytes(range(256)) * 2)
    return path


BAD = [
    (["seed=abc"], "seed: expected an integer >= 0, got 'abc'"),
    (["seed=-1", "env.map=generated"], "seed: expected an integer >= 0, got -1"),
    (["tracking.uri=garbage://x"], "tracking.uri: expected an MLflow store such as"),
    (["train.init_from=CORRUPT"], "train.init_from: checkpoint"),
    (["device=cuda"], "device: expected 'cpu' here"),
    (["device=tpu"], "device: expected one of ['cpu', 'cuda', 'mps']"),
    (["train.frames=0"], "train.frames: expected a positive integer, got 0"),
    (["shaping.base=1e308"], "shaping.base: expected at most 3.4e+35"),
    (["shaping.base=nan"], "shaping.base: expected a positive number"),
    (["foo=1"], "Could not override 'foo'"),
    (["env.map=["], "cannot read the override 'env.map=['"),
    (["env.start=[9,9]"], "env.start: map 'empty5x5': start (9, 9) is outside the 5x5 map"),
    (["env.start=[1]"], "env.start: expected one of ['fixed', 'random'] or a tile [row,col]"),
    (["env.start=[0,0]", "env.map=generated"], "env.start: a tile needs one map"),
    (["train.resume=true"], "train.resume: no earlier run 'ppo-all-empty5x5-s0'"),
    (["task=evaluate", "seed=abc"], "seed: expected an integer >= 0"),
    (["task=evaluate", "env.start=[0,1]", "env.map=kitchen12x8"], "env.start: map 'kitchen12x8': start (0, 1)"),
    # Refused before the run exists (they used to fail after the whole training, or name the wrong key).
    (["train.checkpoint_every=0"], "train.checkpoint_every: expected a positive integer, got 0"),
    (["train.eval_maps=[nope]"], "train.eval_maps: unknown map 'nope'"),
    (["train.eval_planners=[nope]"], "train.eval_planners: unknown planner 'nope'; expected names from"),
    (["train.eval_episodes=0"], "train.eval_episodes: expected a positive integer, got 0"),
    (["train.eval_policies=[policy_sample]"], "train.eval_policies: expected 'policy' first"),
    (["train.eval_policies=[policy,nope]"], "train.eval_policies: unknown registry entry 'nope'"),
    (["train.eval_start=sideways"], "train.eval_start: expected one of ['fixed', 'random'], got 'sideways'"),
    (["train.checkpoint_dir=/proc/self/nope/ckpt"], "train.checkpoint_dir: expected a folder that can be written"),
    (["train.checkpoint_dir=FILE/ckpt"], "train.checkpoint_dir: expected a folder, got"),
    (["hydra.run.dir=/proc/self/nope"], "hydra.run.dir: expected a folder that can be written"),
    # Tracking stores that cannot be used: said before any work.
    (["tracking.uri=sqlite:///CORRUPTDB"], "is not a SQLite database"),
    (["tracking.uri=FOLDER"], "tracking.uri: expected an MLflow store such as"),
    (["tracking.uri=http://127.0.0.1:9"], "no answer from the server within 10 s"),
    (["task=evaluate", "tracking.uri=bogus://x"], "tracking.uri: expected an MLflow store such as"),
    (["task=evaluate", "tracking.uri=sqlite:///CORRUPTDB"], "is not a SQLite database"),
    # Maps and memory: a header checked against its data, rows checked against the memory they need.
    (["task=evaluate", "env.map=HUGEMAP"], "expected 1000000 map rows (the header's height), got 2"),
    (["task=evaluate", "env.map=PGMMAP"], "the header says 40x20 pixels (800 bytes), the file holds 1600"),
    (["env.n_envs=200000000"], "env.n_envs: 200000000 rows of a 5x5 map need about"),
    # Hints that lead somewhere: the nearest real keys (not +key, which nothing reads), how to quote.
    (["train.frame=5"], "Could not override 'train.frame': no such key; the nearest valid keys are ['train.frames'"),
    (["env.map=/tmp/\u00e9/room.txt"], "quote a value with such characters, e.g. 'env.map=\"/tmp/\u00e9/room.txt\"'"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_cli__bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, corrupt, args, message):
    if args == ["device=cuda"] and torch.cuda.is_available():
        pytest.skip("this torch sees a GPU")
    (tmp_path / "file.txt").write_text("a file, not a folder")
    (tmp_path / "folder").mkdir()
    (tmp_path / "huge.map").write_text("type octile\nheight 1000000\nwidth 1000000\nmap\n...\n...\n")
    (tmp_path / "floor.pgm").write_bytes(b"P5\n40 20\n255\n" + bytes([254]) * 1600)
    (tmp_path / "floor.yaml").write_text("image: floor.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\n")
    swaps = {"CORRUPTDB": str(corrupt), "CORRUPT": str(corrupt), "FILE": str(tmp_path / "file.txt"),
             "FOLDER": str(tmp_path / "folder"), "HUGEMAP": str(tmp_path / "huge.map"),
             "PGMMAP": str(tmp_path / "floor.yaml")}
    for old, new in swaps.items():
        args = [a.replace(old, new) for a in args]
    code, err = run_cli(tiny(tmp_path) + args, tmp_path)
    assert_one_line_error(code, err, message)
    assert not (tmp_path / "ckpt").exists() and runs(tmp_path) == []


def _history(client: MlflowClient, run_id: str, key: str) -> list[tuple[int, float]]:
    return [(m.step, m.value) for m in client.get_metric_history(run_id, key)]


def test_cli__a_finished_run_resumed_trains_no_further_and_logs_nothing_twice(tmp_path):
    args = tiny(tmp_path)
    assert run_cli(args, tmp_path)[0] == 0
    [run] = runs(tmp_path)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    eval_keys = sorted(k for k in run.data.metrics if k.startswith("zeroshot/"))
    before = {k: _history(client, run.info.run_id, k) for k in [*eval_keys, "perf/frames_per_s"]}
    assert eval_keys and before["perf/frames_per_s"][-1][0] == 2048
    ckpt = tmp_path / "ckpt" / RUN / run.info.run_id / "last.pt"
    assert load_checkpoint(ckpt)["loop"]["frames"] == 2048 and previous_path(ckpt).is_file()
    first = json.loads((tmp_path / "run" / "results.json").read_text())["evaluations"]
    good = tmp_path / "good.pt"
    good.write_bytes(ckpt.read_bytes())

    # A resume (as after a kill during the final evaluation) evaluates again, trains nothing.
    assert run_cli(args + ["train.resume=true"], tmp_path)[0] == 0
    [again] = runs(tmp_path)
    assert again.info.run_id == run.info.run_id and again.info.status == "FINISHED"
    assert {k: _history(client, run.info.run_id, k) for k in before} == before
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["train"]["frames"] == 2048 and doc["train"]["iterations"] == 2
    assert doc["evaluations"] == first  # the same weights, the same seeded evaluation
    assert load_checkpoint(ckpt)["loop"]["frames"] == 2048

    # Another tracking store does not hold the run: one line, no new run anywhere.
    other = tiny(tmp_path, **{"tracking.uri": f"sqlite:///{tmp_path}/other.db", "train.resume": "true"})
    code, err = run_cli(other, tmp_path)
    assert_one_line_error(code, err, f"train.resume: no earlier run {RUN!r} in 'sqlite:///{tmp_path}/other.db'")

    # A damaged last.pt: resume goes on from the previous checkpoint; steps already logged are not sent again.
    ckpt.write_bytes(ckpt.read_bytes()[:100])
    code, err = run_cli(args + ["train.resume=true"], tmp_path)
    assert code == 0, err[-2000:]
    assert len(runs(tmp_path)) == 1 and load_checkpoint(ckpt)["loop"]["frames"] == 2048
    assert {k: _history(client, run.info.run_id, k) for k in before} == before

    # Neither checkpoint readable: one line, nothing trained.
    ckpt.write_bytes(b"PK\x03\x04 cut short")
    previous_path(ckpt).write_bytes(b"garbage")
    code, err = run_cli(args + ["train.resume=true"], tmp_path)
    assert_one_line_error(code, err, "train.resume: checkpoint")
    assert "no readable previous checkpoint" in err

    # Its policy evaluated under another variant= is refused; with none, the checkpoint's is used.
    evaluate = ["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[policy]",
                f"eval.checkpoint={good}", "eval.pictures=false",
                f"hydra.run.dir={tmp_path / 'eval'}"]
    code, err = run_cli(evaluate + ["variant=no_dnut"], tmp_path)
    assert_one_line_error(code, err, "variant=no_dnut: the policy in eval.checkpoint was trained with variant=all")
    assert run_cli(evaluate, tmp_path)[0] == 0


POCKET = "..#.....\n###.....\n........\n"


def test_cli__a_room_with_a_pocket_starts_in_the_floor_and_the_table_says_how_much(tmp_path, capsys):
    (tmp_path / "pocket.txt").write_text(POCKET)
    base = ["task=evaluate", f"env.map={tmp_path / 'pocket.txt'}", "env.start=fixed", "eval.planners=[zigzag]",
            "eval.pictures=false", f"hydra.run.dir={tmp_path / 'a'}"]
    code, err = run_cli(base, tmp_path)
    assert code == 0, err[-2000:]
    doc = json.loads((tmp_path / "a" / "results.json").read_text())
    assert (doc["free_tiles"], doc["reachable_tiles"]) == (20, 18)
    assert doc["planners"][0]["path"][0] == [0, 3, 0] and doc["planners"][0]["coverage"] == 1.0
    table = capsys.readouterr().out
    header = next(line for line in table.splitlines() if line.startswith("planner"))
    row = next(line for line in table.splitlines() if line.startswith("zigzag"))
    assert "of floor" in header and "100.0%" in row and "90.0%" in row
    assert "coverage counts the 18 tiles the start reaches, 90.0% of the 20 free tiles" in table

    # env.start=[row,col] puts the robot on that tile: here in the pocket, 2 of 20 tiles.
    tile = [a for a in base[:-1] if a != "env.start=fixed"] + ["env.start=[0,1]", f"hydra.run.dir={tmp_path / 'b'}"]
    code, err = run_cli(tile, tmp_path)
    assert code == 0, err[-2000:]
    doc = json.loads((tmp_path / "b" / "results.json").read_text())
    assert doc["reachable_tiles"] == 2 and doc["planners"][0]["path"][0] == [0, 1, 0]
    assert "10.0%" in next(line for line in capsys.readouterr().out.splitlines() if line.startswith("zigzag"))


def test_cli__the_default_store_follows_the_working_directory_in_one_process(tmp_path):
    # MLflow caches a store per URI string: a relative sqlite:///mlflow.db must not keep
    # writing to the first directory's file after that directory is gone.
    base = ["task=evaluate", "env.map=empty5x5", "eval.planners=[zigzag]", "eval.pictures=false"]
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir(), second.mkdir()
    assert run_cli(base + [f"hydra.run.dir={first / 'run'}"], first)[0] == 0
    shutil.rmtree(first)
    code, err = run_cli(base + [f"hydra.run.dir={second / 'run'}"], second)
    assert code == 0, err[-2000:]
    client = MlflowClient(tracking_uri=f"sqlite:///{second}/mlflow.db")
    [room] = [r for r in client.search_runs([e.experiment_id for e in client.search_experiments()])
              if "mlflow.parentRunId" not in r.data.tags]
    assert room.info.run_name == "evaluate-empty5x5-s0" and str(second) in room.info.artifact_uri
