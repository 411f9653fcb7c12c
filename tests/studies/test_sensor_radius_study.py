"""study=sensor_radius end to end on two small rooms: trials, the price, the figure and the table."""

from __future__ import annotations

import optuna
import pytest
from mlflow.tracking import MlflowClient

from pipeline.settings.errors import ConfigError
from studies.sensor_radius import radius_value

COMPLETE = optuna.trial.TrialState.COMPLETE


def test_sensor_radius__full_is_no_sensor_and_a_number_is_tiles():
    assert radius_value("full") is None and radius_value("4") == 4 and radius_value(2) == 2


@pytest.mark.slow
def test_sensor_radius__grid_prices_each_radius_against_the_full_map_reference(run_study, tmp_path):
    # greedy as the reference keeps the test fast; known_greedy at "full" is greedy with a turn tie-break.
    doc, study = run_study("sensor_radius", **{"study.radii": "[1,full]", "study.planners": "[known_greedy]",
                                               "study.seeds": "[0]", "study.max_rooms": "2",
                                               "study.reference": "greedy"})
    assert sorted(t.params["radius"] for t in study.trials) == ["1", "full"]
    assert all(t.state == COMPLETE for t in study.trials)
    price = {t.params["radius"]: t.value for t in study.trials}
    # Not knowing costs time: at radius 1 no cheaper than with the whole map.
    assert price["1"] >= price["full"] * 0.95 and price["full"] > 0
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    arts = {a.path for a in client.list_artifacts(doc["parent_run_id"], "figures")}
    assert {"figures/sensor_radius.png", "figures/sensor_radius.md"} <= arts
    assert "| known_greedy |" in (tmp_path / "run" / "sensor_radius.md").read_text()


def test_sensor_radius__refuses_a_radius_below_one():
    from studies.sensor_radius import SensorRadiusStudy
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({"study": {"radii": [0, 4], "planners": ["known_greedy"], "seeds": [0], "max_rooms": 2}})
    with pytest.raises(ConfigError, match="study.radii"):
        SensorRadiusStudy().check(cfg)
