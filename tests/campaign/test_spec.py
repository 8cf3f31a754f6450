"""Campaign files: run i is a pure function of the file and i; bad files get errors naming the key."""

from __future__ import annotations

import pytest

from vehicle_sim.campaign import spec
from vehicle_sim.world.config import ConfigError

BASE = 'name = "t"\nscenario = "loop"\nduration_s = 10.0\nseed = 7\nruns = 3\n'


def _load(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return spec.load(path)


def test_shipped_campaigns_load_and_sample():
    for name in ("smoke", "loop", "hover"):
        c = spec.load(name)
        assert c.name == name and [k for k, _ in c.estimators] == ["srcdkf", "ekf"]
        s = c.run_spec(c.runs - 1)
        assert len(s.params) == len(c.sample) and s.scenario.name == c.scenario.name
    assert spec.load("smoke").scenario.duration_s < 30.0


def test_run_i_depends_on_the_seed_and_i_only(tmp_path):
    a = _load(tmp_path, BASE + '[sample]\nwind_speed_mps = { uniform = [0.0, 5.0] }\nimu_noise_scale = 2.0\n')
    # Another parameter added, another run count: run 2's wind and seed are unchanged.
    b = _load(tmp_path, BASE.replace("runs = 3", "runs = 50") + '[sample]\ngps_latency_s = { uniform = [0.1, 0.2] }\n'
              'wind_speed_mps = { uniform = [0.0, 5.0] }\n', "b.toml")
    ra, rb = a.run_spec(2), b.run_spec(2)
    assert ra.seed == rb.seed and dict(ra.params)["wind_speed_mps"] == dict(rb.params)["wind_speed_mps"]
    assert a.run_spec(2) == ra  # the same call, the same run
    assert len({a.run_spec(i).seed for i in range(20)}) == 20
    winds = [dict(a.run_spec(i).params)["wind_speed_mps"] for i in range(20)]
    assert all(0.0 <= w <= 5.0 for w in winds) and len(set(winds)) == 20
    assert ra.scenario.world.wind.mean_speed_mps == dict(ra.params)["wind_speed_mps"]
    assert ra.world_config.imu.gyro_noise_density_rad_s_sqrt_hz == pytest.approx(
        2.0 * spec.WorldConfig().imu.gyro_noise_density_rad_s_sqrt_hz)
    c = _load(tmp_path, BASE.replace("seed = 7", "seed = 8") + '[sample]\nwind_speed_mps = { uniform = [0.0, 5.0] }\n', "c2.toml")
    assert c.run_spec(2).seed != ra.seed


def test_faults_and_harness_parameters_reach_the_flight(tmp_path):
    c = _load(tmp_path, BASE + '[sample]\ngps_loss_s = 10.0\ngps_loss_start_s = 5.0\ninitial_yaw_error_deg = 30.0\n'
              'mag_disturbance_gauss = { choice = [0.2] }\n')
    s = c.run_spec(0)
    assert [(g.t_start_s, g.t_end_s) for g in s.scenario.world.faults.gps_loss] == [(5.0, 15.0)]
    assert s.scenario.world.faults.mag_disturbance[0].magnitude_gauss == 0.2
    assert s.scenario.harness.initial_yaw_error_deg == 30.0
    assert not _load(tmp_path, BASE + '[sample]\ngps_loss_s = 0.0\n', "n.toml").run_spec(0).scenario.world.faults.gps_loss


@pytest.mark.parametrize("body, message", [
    ('[sample]\nwind_speeed = 1.0\n', "unknown parameter 'wind_speeed'"),
    ('[sample]\nwind_speed_mps = { gamma = [1, 2] }\n', "unknown distribution 'gamma'"),
    ('[sample]\nwind_speed_mps = { uniform = [3, 1] }\n', "low < high"),
    ('[sample]\nwind_speed_mps = { uniform = [1] }\n', "2 numbers"),
    ('[sample]\nimu_noise_scale = { loguniform = [0, 1] }\n', "low > 0"),
    ('[sample]\nimu_noise_scale = -1.0\n', "run 0: imu_noise_scale = -1"),
    ('colour = "red"\n', "unknown key 'colour'"),
])
def test_bad_campaign_files_name_what_is_wrong(tmp_path, body, message):
    with pytest.raises(ConfigError, match=message):
        _load(tmp_path, BASE + body)


def test_bad_top_level_values(tmp_path):
    with pytest.raises(ConfigError, match="runs must be"):
        _load(tmp_path, BASE.replace("runs = 3", "runs = 0"))
    with pytest.raises(ConfigError, match="estimators"):
        _load(tmp_path, BASE + 'estimators = ["ukf"]\n')
    with pytest.raises(ConfigError, match="cannot read"):
        spec.load(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="shipped: hover, loop, smoke"):
        spec.load("nosuch")
