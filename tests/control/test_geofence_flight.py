"""Acceptance (issue 17): a flight that crosses an inclusion fence with GF_ACTION=3 returns,
to a rally point when one is nearer than home; judged on simulation truth."""

import numpy as np

from tests.control.autopilot.test_geofence import polygon, rally
from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.autopilot.status import EventKind
from vehicle_sim.geodesy import Home, ned_to_geodetic
from vehicle_sim.simulate import simulate

HOME = Home()
FENCE = polygon([(-30, -30), (-30, 30), (30, 30), (30, -30)])
FAST = {"GF_ACTION": 3, "MPC_XY_CRUISE": 5.0, "MPC_XY_VEL_MAX": 5.0, "RTL_RETURN_ALT": 5.0, "COM_DISARM_LAND": 0.5}


def _mission_north(north_m: float) -> list[MissionItem]:
    lat, lon, _ = ned_to_geodetic(np.array([north_m, 0.0, 0.0]), HOME)
    return [MissionItem.waypoint(0, lat, lon, 5.0)]


def _flight(rally_items=()):
    r = simulate(_mission_north(70.0), params=FAST, duration_s=70.0, fence=FENCE, rally=rally_items)
    texts = [e.text for e in r.events if e.kind == EventKind.FAILSAFE]
    assert any(t.startswith("Geofence breached: outside the inclusion fence, returning") for t in texts), texts
    truth = r.truth.pos_ned_m
    assert r.exit_reason == "landed"
    assert truth[:, 0].max() < 40.0  # turned back soon after the fence (30 m), never reached 70 m
    return truth[-1]


def test_crossing_an_inclusion_fence_with_gf_action_rtl_returns_home_and_lands():
    end = _flight()
    # Within 3 m: the estimate's home carries the GPS receiver's bias (seed 0: 1.95 m from true home).
    assert np.hypot(end[0], end[1]) < 3.0 and abs(end[2]) < 0.3


def test_with_a_rally_point_nearer_than_home_it_lands_there():
    end = _flight([rally(0, 25.0, 15.0)])  # 29 m from home, 16 m from where it turns back
    assert np.hypot(end[0] - 25.0, end[1] - 15.0) < 3.0 and abs(end[2]) < 0.3  # seed 0: 1.72 m
