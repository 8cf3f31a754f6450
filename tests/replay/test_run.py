"""The replay run: configuration from the log, rejection counting, windows."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.replay.synthetic import stationary_ulog
from tests.replay.test_fixture_log import FIXTURE
from vehicle_sim.replay.formats import read_log
from vehicle_sim.replay.logdata import LogReadError
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.replay.run import AID_SOURCES, nav_config, replay, window
from vehicle_sim.samples import GpsSample, ImuSample


def test_declination_comes_from_the_geomagnetic_model_at_the_first_fix_on_the_log_date():
    log = read_log(FIXTURE)
    cfg = nav_config(log)
    assert cfg.field_date.isoformat() == "2024-03-18"
    # Zurich, 2024: a little over 3 deg east
    assert math.degrees(cfg.declination_default_rad) == pytest.approx(3.2, abs=0.6)


def test_without_a_fix_the_declination_is_zero(tmp_path):
    path = tmp_path / "n.ulg"
    path.write_bytes(stationary_ulog(duration_s=1.0, with_gps=False))
    assert nav_config(read_log(path)).declination_default_rad == 0.0


def test_gps_glitch_is_counted_as_rejected_and_shows_in_the_ratio_columns(tmp_path):
    path = tmp_path / "glitch.ulg"
    path.write_bytes(stationary_ulog(duration_s=8.0, glitch_north_m=40.0))
    result = replay(read_log(path))
    assert result.rejected["gps_p"] >= 4
    ev = result.events["gps_p"]
    glitched = (ev.t_s >= 25.0) & (ev.t_s < 26.0)
    assert np.all(ev.test_ratio[glitched] > 1.0) and not ev.fused[glitched].any()
    assert np.all(ev.test_ratio[ev.t_s < 24.5] < 1.0)
    col = AID_SOURCES.index("gps_p")
    in_glitch = (result.t_s > 25.3) & (result.t_s < 26.0)
    assert np.all(result.aid_fused[in_glitch, col] == 0.0)
    assert np.all(result.aid_ratio[in_glitch, col] > 1.0)
    assert result.fused["gps_p"] == int(ev.fused.sum())


def test_window_keeps_the_samples_inside_it_and_refuses_a_reversed_one(tmp_path):
    path = tmp_path / "n.ulg"
    path.write_bytes(stationary_ulog(duration_s=2.0, with_gps=False))
    log = read_log(path)
    inside = window(log, 20.5, 21.0)
    assert min(s.t_s for s in inside) >= 20.5 and max(s.t_s for s in inside) <= 21.0
    with pytest.raises(LogReadError, match="--from 21.0 is after --to 20.5"):
        window(log, 21.0, 20.5)


@pytest.mark.parametrize(("kind", "attitude"), [("srcdkf", "error15"), ("srcdkf", "additive16"), ("ekf", "error15")])
def test_every_row_equals_the_estimators_own_solution_after_that_imu_sample(tmp_path, kind, attitude):
    path = tmp_path / "outage.ulg"
    path.write_bytes(stationary_ulog(duration_s=16.0, glitch_north_m=40.0))
    log = read_log(path)
    # GPS lost from 29 s: horizontal position and velocity go invalid 5 s later, vertical stays on baro
    log = dataclasses.replace(log, samples=tuple(
        s for s in log.samples if not (isinstance(s, GpsSample) and s.t_s > 29.0)))
    result = replay(log, kind, attitude)

    est = Estimator(kind=kind, attitude=attitude, config=nav_config(log))
    expected = {name: np.full_like(getattr(result, name), np.nan)
                for name in ("q_wxyz", "pos_ned_m", "vel_ned_mps", "accuracy_m")}
    valid = np.zeros_like(result.valid)
    row = 0
    for s in window(log, None, None):
        est.handle(s)
        if isinstance(s, ImuSample):
            if est.aligned:
                sol = est.solution()
                expected["q_wxyz"][row] = sol.q_wxyz
                valid[row] = (sol.attitude_valid, sol.velocity_valid, sol.pos_horiz_valid, sol.pos_vert_valid)
                expected["pos_ned_m"][row] = np.where(valid[row, [2, 2, 3]], sol.pos_ned_m, np.nan)
                expected["vel_ned_mps"][row] = sol.vel_ned_mps if sol.velocity_valid else np.nan
                expected["accuracy_m"][row] = (sol.pos_horiz_accuracy_m, sol.pos_vert_accuracy_m)
            row += 1
    assert row == result.t_s.size
    assert valid[:, 1].any() and not valid[-1, 1] and not valid[-1, 2] and valid[-1, 3]
    np.testing.assert_array_equal(result.valid, valid)
    for name, want in expected.items():
        np.testing.assert_array_equal(getattr(result, name), want, err_msg=name)  # bit for bit, NaN where NaN
