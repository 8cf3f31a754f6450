"""Closed-loop tests: world + estimator + control + autopilot, judged against truth."""

import math

import numpy as np
import pytest

from vehicle_sim.autopilot.mission import MissionItem, paper_loop
from vehicle_sim.autopilot.status import EventKind, FlightMode, MissionState
from vehicle_sim.geodesy import Home
from vehicle_sim.quat import quat_to_euler
from vehicle_sim.scenario import Faults, GpsLoss, GustEvent, Scenario, WindConfig
from vehicle_sim.simulate import Action, ScheduledCommand, Simulation, simulate
from vehicle_sim.world.battery import BatteryConfig
from vehicle_sim.world.world import WorldConfig

from tests.control.truth_nav import TruthNav

HOME = Home()


def _modes(result):
    return [e.text for e in result.events if e.kind == EventKind.MODE_CHANGED]


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    t = np.clip(((p - a) @ d) / (d @ d), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def test_perfect_estimator_hover_stays_within_0_2_m_in_still_air():
    r = simulate(duration_s=25.0, estimator_factory=TruthNav)
    hover = r.t_s > 10.0
    err = r.truth.pos_ned_m[hover] - r.setpoints.pos_sp_ned_m[hover]
    assert np.all(r.setpoints.mode_sub[hover] == FlightMode.HOLD.sub)
    assert np.max(np.hypot(err[:, 0], err[:, 1])) < 0.2
    assert np.max(np.abs(err[:, 2])) < 0.2


def test_takeoff_to_10_m_reaches_it_without_overshoot():
    r = simulate(duration_s=22.0, commands=(ScheduledCommand(0.0, Action.TAKEOFF, 10.0, True),))
    alt = -r.truth.pos_ned_m[:, 2]
    assert "Mode HOLD: takeoff done" in _modes(r)
    assert alt.max() < 11.0
    assert abs(alt[-1] - 10.0) < 0.5


def test_bad_mission_items_are_refused_before_flight():
    bad = [MissionItem.waypoint(0, HOME.lat_deg, HOME.lon_deg, math.nan)]
    with pytest.raises(ValueError, match="altitude"):
        simulate(mission=bad, duration_s=1.0)
    with pytest.raises(ValueError, match="latitude"):
        simulate(mission=[MissionItem.waypoint(0, 91.0, HOME.lon_deg, 5.0)], duration_s=1.0)
    with pytest.raises(ValueError, match="not supported"):
        simulate(mission=[MissionItem(0, 2, 12345)], duration_s=1.0)


def test_arming_is_refused_without_gps_fix():
    sc = Scenario(faults=Faults(gps_loss=(GpsLoss(0.0, 100.0),)))
    r = simulate(scenario=sc, duration_s=6.0)
    refusals = [e.text for e in r.events if e.kind == EventKind.COMMAND_REFUSED]
    assert not r.final_status.armed
    assert any("GPS" in text for text in refusals[-3:])


def test_paper_waypoint_loop():
    r = simulate(mission=paper_loop(HOME.lat_deg, HOME.lon_deg), duration_s=120.0, params={"RTL_RETURN_ALT": 5.0})
    reached = [e.seq for e in r.events if e.kind == EventKind.ITEM_REACHED]
    assert reached == [1, 2, 3, 4, 5]
    assert r.exit_reason == "landed"
    t_reach = {e.seq: e.t_s for e in r.events if e.kind == EventKind.ITEM_REACHED}
    # Navigation solution against the planned polyline (home, WP1..WP4), over the lap.
    home = np.array(r.final_status.home.pos_ned_m[:2])
    corners = [home, *r.mission_ned_m[1:5, :2]]
    lap = (r.t_s >= t_reach[1] - 10.0) & (r.t_s <= t_reach[4])
    nav = r.estimate.pos_ned_m[lap, :2]
    dev = np.min([_seg_dist(nav, corners[i], corners[i + 1]) for i in range(4)], axis=0)
    assert dev.mean() < 0.87
    # The true track passes every waypoint within the requirement.
    origin = r.nav_origin_ned_m[:2]
    for corner in corners[1:]:
        assert np.min(np.linalg.norm(r.truth.pos_ned_m[:, :2] - (corner + origin), axis=1)) < 5.0
    # It lands where its estimate says home is; truth also carries the receiver's bias drift
    # between take-off and landing (not observable), judged over several seeds below.
    assert np.linalg.norm(r.estimate.pos_ned_m[-1, :2] - np.array(r.final_status.home.pos_ned_m[:2])) < 1.0
    assert r.final_status.mission_state == MissionState.COMPLETE


def test_paper_loop_lands_within_3_m_of_home_in_truth_on_most_seeds():
    """The paper's requirement on truth: within 3 m of the take-off point on >= 3 of 4 seeds.

    The landing error is mostly the GPS bias drift over the 2-minute flight (Gauss-Markov,
    1 m / 60 s: about 1.3 m per axis), so a single seed can miss by luck of the draw.
    """
    landed = []
    for seed in (1, 2, 3, 4):
        r = simulate(mission=paper_loop(HOME.lat_deg, HOME.lon_deg), duration_s=120.0,
                     params={"RTL_RETURN_ALT": 5.0}, seed=seed)
        assert r.exit_reason == "landed"
        landed.append(np.linalg.norm(r.truth.pos_ned_m[-1, :2] - r.truth.pos_ned_m[0, :2]))
    assert sum(d < 3.0 for d in landed) >= 3


def test_hover_120_s_in_3_mps_wind_with_gusts():
    wind = WindConfig(mean_speed_mps=3.0, turbulence="gauss_markov", gusts=(GustEvent(60.0, 2.0, 1.5),))
    r = simulate(scenario=Scenario(wind=wind), duration_s=135.0, seed=0)
    hover = r.t_s > 15.0
    sp = r.setpoints.pos_sp_ned_m[hover]
    nav_err = r.estimate.pos_ned_m[hover] - sp
    assert np.hypot(nav_err[:, 0].std(), nav_err[:, 1].std()) < 0.3
    assert nav_err[:, 2].std() < 0.1
    # The hover point in the world frame: the estimate's frame starts at a biased GPS fix.
    true_err = r.truth.pos_ned_m[hover] - (sp + r.nav_origin_ned_m)
    assert np.max(np.hypot(true_err[:, 0], true_err[:, 1])) < 3.0
    eul_true = np.array([quat_to_euler(q) for q in r.truth.q_wxyz[hover]])
    eul_nav = np.array([quat_to_euler(q) for q in r.estimate.q_wxyz[hover]])
    d = eul_nav - eul_true
    d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
    rms_deg = np.degrees(np.sqrt(np.mean(d**2, axis=0)))
    assert rms_deg[0] < 1.0 and rms_deg[1] < 1.0 and rms_deg[2] < 3.0


def test_gps_loss_holds_on_flow_and_baro_then_lands():
    sc = Scenario(faults=Faults(gps_loss=(GpsLoss(12.0, 200.0),)))
    r = simulate(scenario=sc, duration_s=60.0, params={"COM_GPS_LOSS_T": 8.0})
    failsafes = [e for e in r.events if e.kind == EventKind.FAILSAFE]
    assert failsafes[0].text.startswith("GPS lost") and 12.0 < failsafes[0].t_s < 15.0
    assert "GPS lost too long" in failsafes[1].text
    assert failsafes[1].t_s - failsafes[0].t_s == pytest.approx(8.0, abs=0.2)
    holding = (r.t_s > failsafes[0].t_s + 1.0) & (r.t_s < failsafes[1].t_s)
    drift = r.truth.pos_ned_m[holding, :2] - r.truth.pos_ned_m[holding][0, :2]
    assert np.max(np.linalg.norm(drift, axis=1)) < 2.0
    assert r.exit_reason == "landed"


def test_link_loss_returns_and_lands():
    r = simulate(
        duration_s=70.0,
        gcs_link_until_s=10.0,
        params={"COM_DL_LOSS_T": 5, "NAV_DLL_ACT": 2, "RTL_RETURN_ALT": 6.0},
        estimator_factory=TruthNav,
    )
    assert "Mode RTL: Ground link lost: RTL" in _modes(r)
    assert r.exit_reason == "landed"


def test_low_battery_returns_on_the_power_module_samples():
    cfg = WorldConfig(battery=BatteryConfig(capacity_mah=600.0, initial_remaining=0.2))
    r = simulate(duration_s=40.0, world_config=cfg, estimator_factory=TruthNav)
    texts = [e.text for e in r.events]
    assert any(t.startswith("Battery low") for t in texts)
    assert any(t.startswith("Mode RTL: Battery critical") for t in texts)
    # The only battery input is the world's BatterySample stream: its gauge tracks the pack.
    assert r.final_status.battery.remaining == pytest.approx(r.truth.battery_remaining[-1], abs=0.005)


def test_unhealthy_estimator_lands():
    r = simulate(
        duration_s=40.0,
        params={"COM_EST_FS_T": 1.0},
        estimator_factory=lambda w: TruthNav(w, invalid_from_s=12.0),
    )
    land = [e for e in r.events if e.text == "Mode LAND: Estimator unhealthy: landing"]
    assert land and 13.0 <= land[0].t_s < 13.5


def test_simulation_is_deterministic():
    a = simulate(duration_s=8.0, seed=3)
    b = simulate(duration_s=8.0, seed=3)
    assert np.array_equal(a.truth.pos_ned_m, b.truth.pos_ned_m)
    assert [e.text for e in a.events] == [e.text for e in b.events]


def test_steppable_simulation_takes_commands_between_ticks():
    sim = Simulation(estimator_factory=TruthNav)
    sim.run_until(1.0)
    assert sim.autopilot.arm().accepted
    assert sim.autopilot.takeoff(3.0).accepted
    sim.run_until(9.0)
    assert sim.autopilot.mode == FlightMode.HOLD
    assert abs(-sim.world.truth.pos_ned_m[2] - 3.0) < 0.3


def test_bad_run_arguments_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="duration_s"):
        simulate(duration_s=math.nan)
    with pytest.raises(ValueError, match="log_rate_hz"):
        simulate(duration_s=1.0, log_rate_hz=0.0)
    with pytest.raises(ValueError, match="NAV_ACC_RAD"):
        simulate(duration_s=1.0, params={"NAV_ACC_RAD": -3.0})


def test_flying_on_an_empty_pack_with_the_failsafe_off_ends_on_the_ground():
    """Issue 21, item 11: a depleted battery sags and limits thrust (truth, not the gauge)."""
    cfg = WorldConfig(battery=BatteryConfig(capacity_mah=600.0, initial_remaining=0.2))
    r = simulate(
        duration_s=150.0,
        world_config=cfg,
        params={"COM_LOW_BAT_ACT": 0, "MIS_TAKEOFF_ALT": 10.0},
        estimator_factory=TruthNav,
        stop_when_landed=False,
    )
    t = r.t_s
    height_m = -r.truth.pos_ned_m[:, 2]
    empty = np.flatnonzero(r.truth.battery_remaining <= 0.0)
    assert empty.size, "the pack never ran empty"
    t_empty = t[empty[0]]
    flying = (t > 15.0) & (t < t_empty)
    assert flying.any() and np.all(np.abs(height_m[flying] - 10.0) < 1.0)  # holds while it has charge
    assert r.truth.on_ground[-1] and height_m[-1] < 0.5
    assert t[np.flatnonzero(height_m > 5.0)[-1]] > t_empty  # it came down after the pack ran out
