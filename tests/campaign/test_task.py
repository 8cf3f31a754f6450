"""The worker's task: rows of flattened eval keys; a flight that raises is a row with its error."""

from __future__ import annotations

import dataclasses

import numpy as np

from vehicle_sim.campaign import spec, task
from vehicle_sim.evaluation.monte_carlo import NeesSeries


def test_flatten_names_axes_and_keeps_nulls():
    flat = task.flatten({"estimation": {"position_rmse_m": [1, 2, 3], "attitude_rmse_deg": [4, 5, 6]},
                         "estimator_cost_us": {"by_source": {"gps": 9.0}}, "hover": None, "two": [1, 2]})
    assert flat == {"estimation.position_rmse_m.n": 1, "estimation.position_rmse_m.e": 2,
                    "estimation.position_rmse_m.d": 3, "estimation.attitude_rmse_deg.roll": 4,
                    "estimation.attitude_rmse_deg.pitch": 5, "estimation.attitude_rmse_deg.yaw": 6,
                    "estimator_cost_us.by_source.gps": 9.0, "hover": None, "two.0": 1, "two.1": 2}


def test_nees_is_thinned_to_one_epoch_a_second():
    t = np.arange(0.0, 10.0, 0.04)
    series = NeesSeries(t, np.arange(len(t), dtype=float), {k: np.ones(len(t)) for k in ("position", "velocity", "attitude")})
    cols = task.nees_columns(series)
    assert cols["nees.t_s"] == [float(i) for i in range(10)] and cols["nees.full"][1] == 25.0
    assert set(cols) == {"nees.t_s", "nees.full", "nees.position", "nees.velocity", "nees.attitude"}


def test_a_flight_that_raises_becomes_a_row_with_its_error():
    run = dataclasses.replace(spec.load("smoke").run_spec(3), estimators=(("ekf", "additive16"),))
    (row,) = task.fly(run)
    assert row["run"] == 3 and row["estimator"] == "ekf" and row["seed"] == run.seed
    assert row["error"].startswith("ValueError:") and "error15" in row["error"]
    assert row["param.wind_speed_mps"] == dict(run.params)["wind_speed_mps"]
