"""`--profile`: which noise figures a replay runs, and what the JSON says about them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.replay.synthetic import stationary_ulog
from tests.replay.test_replay import run_cli
from tests.replay.ulog_writer import ULogWriter
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.replay.formats import read_log
from vehicle_sim.replay.tuning import tune


@pytest.fixture(scope="module")
def quiet_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("tuning") / "still.ulg"
    path.write_bytes(stationary_ulog(duration_s=6.0))
    return path


def vibrating_log(tmp_path, params: dict[str, float]):
    """Two seconds of a running airframe: 0.1 m/s^2/sqrt(Hz) of vibration on the accelerometer."""
    rng = np.random.default_rng(2)
    w = ULogWriter(0)
    for name, value in params.items():
        w.param(name, value)
    w.topic("sensor_combined", [("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
                                ("float[3]", "accelerometer_m_s2")])
    for i in range(500):
        accel = np.array([0.0, 0.0, -9.8]) + rng.normal(0.0, 0.1 / np.sqrt(0.004), 3)
        w.write("sensor_combined", {"timestamp": 1_000_000 + 4000 * i, "gyro_rad": (0, 0, 0),
                                    "gyro_integral_dt": 4000, "accelerometer_m_s2": accel})
    path = tmp_path / "shaking.ulg"
    path.write_bytes(w.to_bytes())
    return read_log(path)


def test_auto_keeps_the_sim_figures_on_a_quiet_imu(quiet_log):
    t = tune(read_log(quiet_log), "auto")
    assert (t.profile, t.from_autopilot) == ("sim", {})
    assert t.reason.startswith("auto: vibration 0.00")
    base = NavConfig()
    assert t.config.accel_noise_mps2_rthz == base.accel_noise_mps2_rthz
    assert t.config.heading_noise_rad == base.heading_noise_rad


def test_auto_takes_the_real_profile_and_the_autopilots_own_figures_on_a_vibrating_airframe(tmp_path):
    log = vibrating_log(tmp_path, {"EKF2_ACC_NOISE": 0.5, "EKF2_GPS_DELAY": 110.0})
    t = tune(log, "auto")
    assert t.profile == "real" and t.vibration_mps2_rthz == pytest.approx(0.1, rel=0.15)
    assert t.config.accel_noise_mps2_rthz == pytest.approx(0.05)  # EKF2_ACC_NOISE 0.5 at 100 Hz
    assert t.config.gyro_noise_rad_s_rthz == pytest.approx(1.5e-3)  # not in the log: the real profile's
    assert t.describe() == [
        f"profile: real ({t.reason})",
        "from the autopilot's parameters: accel_noise_mps2_rthz 0.05 (EKF2_ACC_NOISE)",
    ]
    # asked for by name, a profile is used as it is
    assert tune(log, "sim").config.accel_noise_mps2_rthz == NavConfig().accel_noise_mps2_rthz


def test_the_json_names_the_profile_the_reference_and_when_the_filter_aligned(quiet_log, tmp_path, capsys):
    out = tmp_path / "m.json"
    assert run_cli(quiet_log, "--profile", "real", "--json", out) == 0
    assert "profile: real (requested)" in capsys.readouterr().out
    summary = json.loads(out.read_text())
    assert summary["profile"]["name"] == "real" and summary["profile"]["reason"] == "requested"
    assert summary["reference"] == "EKF2 (vehicle_attitude+vehicle_local_position)"
    assert 0.99 <= summary["aligned_at_s"] < 3.0  # 1 s of IMU windows at rest, from the first sample
    assert summary["second_opinion"] is None


def test_a_bad_profile_file_is_a_clear_error(quiet_log, tmp_path, capsys):
    bad = tmp_path / "mine.toml"
    bad.write_text("[gps]\ngps_pos_noise_m = 1.0\n")
    assert run_cli(quiet_log, "--profile", bad) == 2
    err = capsys.readouterr().err
    assert err == f"vehicle-sim replay: error: profile {bad}: unknown key gps.gps_pos_noise_m\n"
