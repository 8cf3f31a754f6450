"""Scenario files: wind and faults from TOML, with errors naming key and file."""

from __future__ import annotations

from pathlib import Path

import pytest

from vehicle_sim.scenario import Scenario, load_scenario
from vehicle_sim.world.config import ConfigError

EXAMPLES = Path(__file__).resolve().parents[2] / "vehicle_sim" / "world" / "scenarios"


def test_the_docstring_example_loads(tmp_path):
    import vehicle_sim.scenario as module

    text = module.__doc__.split("::", 1)[1].split("The world applies")[0]
    path = tmp_path / "s.toml"
    path.write_text("\n".join(line[4:] for line in text.splitlines()))
    s = load_scenario(path)
    assert s.name == "loop_gust_gps_loss"
    assert s.wind.turbulence == "dryden" and s.wind.gusts[0].amplitude_mps == 1.5
    assert s.faults.gps_loss[0].t_end_s == 90.0
    assert s.faults.gps_jump[0].bearing_deg == 90.0
    assert s.faults.mag_disturbance[0].axis == "x"
    assert s.faults.baro_spike[0].magnitude_m == 5.0
    assert s.faults.flow_dropout[0].t_start_s == 220.0


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    assert isinstance(load_scenario(path), Scenario)


def test_unknown_fault_key_names_key_and_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[[faults.gps_loss]]\nt_start_s = 1.0\nt_stop_s = 2.0\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert "faults.gps_loss[0].t_stop_s" in str(err.value) and str(path) in str(err.value)


def test_bad_values_are_rejected_with_their_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[wind]\nturbulence = "hurricane"\n')
    with pytest.raises(ConfigError, match="wind.turbulence"):
        load_scenario(path)
    path.write_text("[[faults.mag_disturbance]]\nt_start_s = 5.0\nt_end_s = 1.0\n")
    with pytest.raises(ConfigError, match=r"faults.mag_disturbance\[0\].t_end_s"):
        load_scenario(path)


def test_shipped_scenarios_load_by_name():
    from vehicle_sim.scenario import shipped_scenarios

    names = set(shipped_scenarios())
    assert {"hover_light_breeze", "loop_gust", "gps_outage", "gps_glitch", "mag_disturbed", "mag_anomaly"} <= names
    assert load_scenario("loop_gust").wind.gusts[0].t_start_s == 30.0
    with pytest.raises(ConfigError, match="no shipped scenario"):
        load_scenario("no_such_scenario")
