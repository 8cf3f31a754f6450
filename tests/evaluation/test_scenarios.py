from pathlib import Path

import pytest

from vehicle_sim.autopilot.mission import MavCmd
from vehicle_sim.evaluation import scenarios
from vehicle_sim.simulate import Action
from vehicle_sim.world.config import ConfigError

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.mark.parametrize("name", scenarios.BUILTIN)
def test_every_builtin_scenario_resolves_from_its_file(name):
    sc = scenarios.resolve(name)
    assert sc.name == name
    assert Path(sc.source).parent == scenarios.SCENARIO_DIR
    assert sc.duration_s > 0 and sc.description


def test_hover_holds_540_s_at_5_m_in_light_wind():
    sc = scenarios.resolve("hover")
    loiter = [it for it in sc.mission if it.command == MavCmd.NAV_LOITER_TIME]
    assert len(loiter) == 1 and loiter[0].param1 == 540.0 and loiter[0].z == 5.0
    assert sc.hover and sc.world.wind.mean_speed_mps == 3.0
    assert sc.duration_s > 540.0 + 30.0


def test_loop_is_the_paper_square_with_a_gust_near_30_s():
    sc = scenarios.resolve("loop")
    wps = [it for it in sc.mission if it.command == MavCmd.NAV_WAYPOINT]
    assert len(wps) == 4 and all(it.param2 == 3.0 for it in wps)
    speed = [it for it in sc.mission if it.command == MavCmd.DO_CHANGE_SPEED]
    assert speed[0].param2 == 2.0
    gust = sc.world.wind.gusts[0]
    assert 25.0 <= gust.t_start_s <= 35.0 and gust.amplitude_mps == 1.5


def test_gps_outage_failsafe_timeout_outlasts_the_60_s_outage():
    sc = scenarios.resolve("gps-outage")
    ((start, end),) = sc.gps_outages_s
    assert end - start == 60.0
    assert sc.params["COM_GPS_LOSS_T"] > end - start
    assert sc.commands[0].action == Action.TAKEOFF and sc.commands[-1].t_s > end


def test_faults_schedules_one_of_each():
    f = scenarios.resolve("faults").world.faults
    assert f.gps_jump[0].offset_m == 50.0
    assert f.mag_disturbance and f.baro_spike and f.flow_dropout


def test_agile_starts_with_a_large_heading_error():
    sc = scenarios.resolve("agile")
    assert abs(sc.harness.initial_yaw_error_deg) >= 45.0
    assert sc.params["MPC_XY_CRUISE"] > 2.0


def test_a_mission_path_is_flown_with_defaults():
    sc = scenarios.resolve(str(MISSIONS / "loop.plan"))
    assert sc.name == "loop" and len(sc.mission) == 6
    assert sc.home is not None and sc.params["MIS_RTL_AFTER"] == 1
    assert 60.0 < sc.duration_s < 600.0
    assert not sc.hover
    assert scenarios.resolve(str(MISSIONS / "hover.waypoints")).hover


def test_unknown_name_lists_the_choices():
    with pytest.raises(ConfigError, match="hover, loop, gps-outage"):
        scenarios.resolve("hovr")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("duration = 3.0\n", "unknown key 'duration'"),
        ("duration_s = -1.0\n", "duration_s"),
        ("[params]\nNO_SUCH_PARAM = 1\n", "NO_SUCH_PARAM"),
        ("[params]\nMPC_XY_P = 99.0\n", "MPC_XY_P"),
        ("[[commands]]\naction = 'fly'\n", "action"),
        ("mission = 'missing.plan'\n", "cannot read"),
        ("[wind]\nturbulence = 'storm'\n", "turbulence"),
    ],
)
def test_bad_scenario_file_names_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        scenarios.resolve(str(path))


def test_gps_outage_no_flow_loses_gps_and_flow_together_for_60_s_in_a_5_m_hover():
    sc = scenarios.resolve("gps-outage-no-flow")
    (gps,), (flow,) = sc.world.faults.gps_loss, sc.world.faults.flow_dropout
    assert (gps.t_start_s, gps.t_end_s) == (flow.t_start_s, flow.t_end_s)
    assert gps.t_end_s - gps.t_start_s == 60.0
    assert sc.hover and sc.params["COM_GPS_LOSS_T"] > 60.0


@pytest.mark.parametrize("name", scenarios.BUILTIN)
def test_every_builtin_scenario_runs_on_either_profile(name):
    paper = scenarios.resolve(name)
    real = paper.with_profile("realistic")
    assert paper.world_profile == "paper" and real.world_profile == "realistic"
    assert real.with_profile("paper").world.world == paper.world.world
    assert real.mission == paper.mission and real.world.faults == paper.world.faults


def test_loop_flies_in_3_mps_gusty_wind_on_realistic_and_as_before_on_paper():
    paper = scenarios.resolve("loop")
    real = paper.with_profile("realistic")
    assert paper.world.wind.mean_speed_mps == 2.0 and paper.world.wind.turbulence == "dryden"
    hover = scenarios.resolve("hover").world.wind
    assert real.world.wind.mean_speed_mps == 3.0
    assert (real.world.wind.turbulence, real.world.wind.gm_sigma_horizontal_mps) == (
        hover.turbulence, hover.gm_sigma_horizontal_mps)
    assert real.world.wind.gusts == paper.world.wind.gusts


def test_a_scenario_file_can_ask_for_the_realistic_profile(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nduration_s = 10.0\n[world]\nprofile = "realistic"\n'
                 '[realistic_wind]\nmean_speed_mps = 4.0\n')
    sc = scenarios.resolve(str(f))
    assert sc.world_profile == "realistic" and sc.world.wind.mean_speed_mps == 4.0
    f.write_text('name = "s"\n[world]\nprofile = "gritty"\n')
    with pytest.raises(ConfigError, match="profile"):
        scenarios.resolve(str(f))
