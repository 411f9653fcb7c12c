"""What a resume (and a study's recipe) counts as a change of settings."""

from __future__ import annotations

from components.training.run_state.resume import config_changes, flat_changes


def test_resume_changes__a_key_added_since_at_its_null_default_is_no_change():
    assert flat_changes({"train.frames": 10}, {"train.frames": 10, "train.stop_when_solved": None}) == []
    assert flat_changes({"train.frames": 10}, {"train.frames": 10, "train.stop_when_solved": True}) == [
        "train.stop_when_solved: (unset) -> True"]
    assert flat_changes({"env.map": "a"}, {"env.map": "b"}) == ["env.map: 'a' -> 'b'"]


def test_config_changes__the_generator_counts_only_for_generated_rooms():
    saved = {"env": {"map": "empty5x5", "generator": {"furniture_density": 0.15}}, "train": {"frames": 10}}
    now = {"env": {"map": "empty5x5", "generator": {"furniture_density": 0.3}},
           "train": {"frames": 10, "progress": False}}
    assert config_changes(saved, now) == []  # the generator is not used, progress is operational
    moved = {**now, "env": {**now["env"], "map": "generated"}}
    assert "env.map: 'empty5x5' -> 'generated'" in config_changes(saved, moved)
