"""Typed configuration from TOML: values load, and every mistake names its key and file."""

from __future__ import annotations

import pytest

from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.config import ConfigError, load_toml
from vehicle_sim.world.world import WorldConfig


def _write(tmp_path, text: str):
    path = tmp_path / "vehicle.toml"
    path.write_text(text)
    return path


def test_world_config_loads_nested_tables(tmp_path):
    path = _write(
        tmp_path,
        """
physics_rate_hz = 1000
[airframe]
mass_kg = 2.0
inertia_kg_m2 = [0.03, 0.035, 0.06]
[imu]
gyro_noise_density_rad_s_sqrt_hz = 4.9e-5
[gps]
rate_hz = 5
""",
    )
    cfg = WorldConfig.from_toml(path)
    assert cfg.airframe.mass_kg == 2.0
    assert cfg.airframe.inertia_kg_m2 == (0.03, 0.035, 0.06)
    assert cfg.imu.gyro_noise_density_rad_s_sqrt_hz == 4.9e-5
    assert cfg.gps.rate_hz == 5.0
    assert cfg.mag == WorldConfig().mag


def test_unknown_key_names_the_key_and_the_file(tmp_path):
    path = _write(tmp_path, "[imu]\ngyro_nosie_density = 1e-4\n")
    with pytest.raises(ConfigError) as err:
        WorldConfig.from_toml(path)
    assert "imu.gyro_nosie_density" in str(err.value) and str(path) in str(err.value)


def test_bad_value_names_the_key_and_the_file(tmp_path):
    path = _write(tmp_path, "[airframe]\nmass_kg = -1.8\n")
    with pytest.raises(ConfigError) as err:
        WorldConfig.from_toml(path)
    assert "airframe.mass_kg" in str(err.value) and str(path) in str(err.value)


def test_wrong_type_names_the_key(tmp_path):
    path = _write(tmp_path, '[airframe]\nmass_kg = "heavy"\n')
    with pytest.raises(ConfigError, match="airframe.mass_kg"):
        WorldConfig.from_toml(path)
    path = _write(tmp_path, "[airframe]\ninertia_kg_m2 = [0.03, 0.03]\n")
    with pytest.raises(ConfigError, match="airframe.inertia_kg_m2"):
        WorldConfig.from_toml(path)


def test_sensor_rate_that_does_not_divide_the_physics_rate_is_rejected(tmp_path):
    path = _write(tmp_path, "[mag]\nrate_hz = 33\n")
    with pytest.raises(ConfigError, match="mag.rate_hz"):
        WorldConfig.from_toml(path)


def test_unreadable_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        WorldConfig.from_toml(tmp_path / "missing.toml")
    path = _write(tmp_path, "[airframe\n")
    with pytest.raises(ConfigError, match=str(path)):
        WorldConfig.from_toml(path)


def test_a_single_table_can_be_read_on_its_own(tmp_path):
    path = _write(tmp_path, "[airframe]\nmass_kg = 1.5\n[other]\nx = 1\n")
    assert load_toml(Airframe, path, table="airframe").mass_kg == 1.5


def test_airframe_that_cannot_lift_itself_is_rejected():
    with pytest.raises(ConfigError, match="omega_max_rad_s"):
        Airframe(omega_max_rad_s=200.0)


def test_airframe_loads_from_its_table_and_names_a_bad_key(tmp_path):
    path = _write(tmp_path, "[airframe]\nmass_kg = 2.2\n")
    assert Airframe.from_toml(path).mass_kg == 2.2
    path = _write(tmp_path, "[airframe]\nmas_kg = 2.2\n")
    with pytest.raises(ConfigError, match=r"airframe\.mas_kg"):
        Airframe.from_toml(path)
