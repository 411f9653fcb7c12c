"""The training task's zero-shot check leaves out a policy whose input does not fit the env."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from components.env.maps.rooms import load_room
from pipeline.evaluate.zero_shot import _acting
from pipeline.settings.load import load_settings

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def _settings(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return load_settings(compose("config", overrides=list(overrides)))


@pytest.mark.parametrize(("sensor", "misfit"), [("4", "cleaner"), ("null", "cleaner_online")])
def test_zero_shot__skips_the_shipped_policy_of_the_other_observation(sensor, misfit):
    settings = _settings(f"env.sensor.radius={sensor}")
    planners = settings.planners.build(["cleaner", "cleaner_online", "zigzag"])
    acting, misfits = _acting(planners, settings, load_room("kitchen12x8"))
    assert misfits == [misfit]
    assert set(acting) == {"cleaner", "cleaner_online", "zigzag"} - {misfit}
