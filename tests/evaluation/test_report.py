import dataclasses
from collections import defaultdict

import numpy as np
import pytest

from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.evaluation import report
from vehicle_sim.evaluation.scenarios import resolve
from vehicle_sim.scenario import Faults, GpsLoss, Scenario

from tests.evaluation import crafted

OFFSET = np.array([2.0, -1.0, 0.5])


def _line_mission():
    """Take off at (0, 0), then one waypoint 40 m north (estimator frame)."""
    items = (crafted.takeoff_item(0, 32.06, 118.79), MissionItem.waypoint(1, 32.0604, 118.79, 5.0, acceptance_radius_m=3.0))
    ned = np.array([[0.0, 0.0, -5.0], [40.0, 0.0, -5.0]])
    return items, ned


def test_an_offset_track_gives_its_offset_as_deviation_and_lap_time():
    items, ned = _line_mission()
    t = np.arange(0.0, 30.0, 0.1)
    north = np.clip((t - 5.0) * 2.0, 0.0, 40.0)
    nav = np.column_stack([north, np.full_like(t, 0.5), np.full_like(t, -5.0)])
    true = nav + np.array([0.0, 0.3, 0.0]) + OFFSET  # world frame: 0.8 m east of the route
    seq = np.where(t < 5.0, 0, 1)
    events = [crafted.reached(5.0, 0), crafted.reached(25.0, 1)]
    r = crafted.sim_result(t, nav, true, nav, items, ned, seq, events, exit_reason="landed")
    m = report.mission_figures(r, OFFSET)
    assert m["waypoints_total"] == 2 and m["waypoints_reached"] == 2 and m["landed"] is True
    assert m["mean_track_deviation_m"] == pytest.approx(0.5)
    assert m["max_track_deviation_m"] == pytest.approx(0.5)
    assert m["mean_track_deviation_true_m"] == pytest.approx(0.8)
    assert m["lap_time_s"] == pytest.approx(20.0)


def test_an_unfinished_route_has_no_lap_time_and_counts_only_reached_items():
    items, ned = _line_mission()
    t = np.arange(0.0, 10.0, 0.1)
    nav = np.column_stack([t, np.zeros_like(t), np.full_like(t, -5.0)])
    r = crafted.sim_result(t, nav, nav + OFFSET, nav, items, ned, np.where(t < 2.0, 0, 1), [crafted.reached(2.0, 0)])
    m = report.mission_figures(r, OFFSET)
    assert m["waypoints_reached"] == 1 and m["lap_time_s"] is None and m["landed"] is False
    assert m["mean_track_deviation_m"] == pytest.approx(0.0)


def test_hover_figures_are_about_the_setpoint_after_it_settles():
    t = np.arange(0.0, 60.0, 0.04)
    sp = np.tile([1.0, 2.0, -5.0], (len(t), 1))
    ang = 2 * np.pi * t / 10.0
    nav = sp + np.column_stack([0.3 * np.cos(ang), 0.3 * np.sin(ang), np.zeros_like(t)])
    true = nav + np.array([0.4, 0.0, 0.0]) + OFFSET
    r = crafted.sim_result(t, nav, true, sp)
    hover, hover_true, mask = report.hover_figures(r, OFFSET)
    assert not mask[t < report.HOVER_SETTLE_S].any() and mask[t > report.HOVER_SETTLE_S + 0.1].all()
    assert hover["north_1sigma_m"] == pytest.approx(0.3 / np.sqrt(2), rel=0.02)
    assert hover["max_horizontal_m"] == pytest.approx(0.3, rel=1e-6)
    assert hover_true["max_horizontal_m"] == pytest.approx(0.7, rel=1e-3)
    assert hover_true["down_1sigma_m"] == pytest.approx(0.0, abs=1e-9)


def test_estimation_figures_of_a_known_error():
    t = np.arange(0.0, 10.0, 0.04)
    k = len(t)
    true_world = np.column_stack([np.sin(t), np.cos(t), -5.0 + 0 * t])
    err = np.array([0.3, -0.4, 0.1])
    est = true_world - OFFSET + err
    yaw = np.radians(2.0)
    q_est = np.tile([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], (k, 1))
    P_diag = np.r_[np.full(3, 0.01), np.full(12, 1.0)]
    gps_true = true_world[:5]
    gps = (t[:5], gps_true - OFFSET + np.array([1.0, 0.0, -2.0]), gps_true)
    rec = crafted.recording(t, est, true_world, OFFSET, P_diag, q_est=q_est, gps=gps)
    e = report.estimation_figures(rec)
    assert e["position_rmse_m"] == pytest.approx(list(np.abs(err)))
    assert e["attitude_rmse_deg"] == pytest.approx([0.0, 0.0, 2.0], abs=1e-9)
    assert e["max_attitude_error_deg"] == pytest.approx(2.0)
    expected_nees = np.sum(err**2) / 0.01 + yaw**2
    assert e["nees_mean"] == pytest.approx(expected_nees)
    assert e["nees_band_fraction"] == 1.0  # 26.0 lies inside [6.262, 27.488]
    small = crafted.recording(t, true_world - OFFSET + 0.3 * err, true_world, OFFSET, P_diag, q_est=q_est, gps=gps)
    assert report.estimation_figures(small)["nees_band_fraction"] == 0.0  # 2.3: below the band
    assert e["gps_raw_position_rmse_m"] == pytest.approx([1.0, 0.0, 2.0])
    cost = report.cost_figures(rec)
    assert cost["time_update_median"] == 20.0 and cost["measurement_update_median"] == 7.0


def test_outage_drift_and_rejections_are_reported_for_fault_scenarios():
    sc = resolve("hover")
    sc_faults = dataclasses.replace(sc, world=Scenario("x", "y", sc.world.wind, Faults(gps_loss=(GpsLoss(2.0, 6.0),))))
    t = np.arange(0.0, 10.0, 0.04)
    true_world = np.zeros((len(t), 3))
    drift = np.clip(t - 2.0, 0.0, 4.0) * 0.25  # 1 m of drift over the outage
    est = true_world - OFFSET + np.column_stack([0.2 + drift, 0 * t, 0 * t])
    rec = crafted.recording(t, est, true_world, OFFSET, np.ones(15))
    aid = [crafted.aid_history("gps_p", [False, True, True]), crafted.aid_history("baro", [True])]
    r = crafted.sim_result(t, est, true_world, est, aid=aid)
    f = report.fault_figures(sc_faults, r, rec)
    assert f["gps_outage_drift_m"] == pytest.approx(1.0, abs=0.011)
    assert f["rejected"] == {"gps": 2, "mag": 0, "baro": 1, "flow": 0}
    assert report.fault_figures(sc, r, rec) is None


def test_yaw_settle_time_is_when_the_error_last_leaves_the_bound():
    t = np.arange(0.0, 10.0, 1.0)
    err = np.array([60.0, 30.0, 6.0, 4.0, 5.5, 2.0, 1.0, 0.0, 0.0, 0.0])
    assert report.yaw_settle_s(t, err) == 5.0
    assert report.yaw_settle_s(t, np.zeros(10)) == 0.0
    assert report.yaw_settle_s(t, np.full(10, 9.0)) == float("inf")


def test_the_table_says_a_yaw_error_inside_the_bound_from_the_start_instead_of_settles_at_0():
    rep = {key: None for key in ("estimator_cost_us", "faults", "hover", "hover_true", "mission",
                                 "realtime_factor", "sim_duration_s")}
    rep |= {"estimator": "srcdkf", "attitude_mode": "error15", "scenario": "loop", "seed": 0, "description": "d",
            "estimation": defaultdict(lambda: None, yaw_settle_s=0.0)}
    (row,) = [ln for ln in report.format_table([rep]).splitlines() if "yaw" in ln]
    assert row.split()[-2:] == ["the", "start"] and "settles" not in row
    rep["estimation"]["yaw_settle_s"] = 12.5
    (row,) = [ln for ln in report.format_table([rep]).splitlines() if "yaw" in ln]
    assert row.endswith("12.5")
