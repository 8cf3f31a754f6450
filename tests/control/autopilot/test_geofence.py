"""Geofence and rally points in the autopilot (issue 17): validation, breach, actions, RTL target."""

import math

import pytest

from tests.control.autopilot.harness import Harness, latlon
from vehicle_sim.autopilot.geofence import FenceCmd, Geofence, check_fence, check_rally
from vehicle_sim.autopilot.mission import MissionItem, MissionResult
from vehicle_sim.autopilot.status import EventKind, FlightMode


def _at(seq, n, e, command, param1=0.0, frame=0, z=0.0):
    lat, lon = latlon(n, e)
    return MissionItem(seq, frame, command, 0, 1, param1, 0.0, 0.0, 0.0,
                       round(lat * 1e7), round(lon * 1e7), z, mission_type=1)  # fmt: skip


def polygon(corners, inclusion=True, first=0):
    cmd = FenceCmd.POLYGON_VERTEX_INCLUSION if inclusion else FenceCmd.POLYGON_VERTEX_EXCLUSION
    return [_at(first + i, n, e, cmd, float(len(corners))) for i, (n, e) in enumerate(corners)]


def circle(seq, n, e, radius_m, inclusion=True):
    return _at(seq, n, e, FenceCmd.CIRCLE_INCLUSION if inclusion else FenceCmd.CIRCLE_EXCLUSION, radius_m)


def rally(seq, n, e, alt_m=10.0):
    return _at(seq, n, e, FenceCmd.RALLY_POINT, frame=3, z=alt_m)


SQUARE = [(-50, -50), (-50, 50), (50, 50), (50, -50)]


def test_inside_means_in_some_inclusion_zone_and_in_no_exclusion_zone():
    h = Harness()
    h.tick()
    items = polygon(SQUARE) + [circle(4, 100, 0, 20.0)] + polygon([(0, 0), (0, 10), (10, 10), (10, 0)], False, 5)
    assert check_fence(items) is None
    fence = Geofence.zones_from(items, h.ap.item_to_ned)
    assert fence.outside(-40, 40) == ""
    assert fence.outside(110, 5) == ""  # in the circle, outside the square
    assert fence.outside(75, 0) == "outside the inclusion fence"
    assert fence.outside(5, 5) == "inside an exclusion zone"
    assert Geofence.zones_from(polygon([(0, 0), (0, 10), (10, 0)], False), h.ap.item_to_ned).outside(50, 50) == ""


@pytest.mark.parametrize(
    ("items", "result"),
    [
        (polygon(SQUARE)[:3], MissionResult.INVALID_PARAM1),  # says 4 vertices, has 3
        ([circle(0, 0, 0, math.nan)], MissionResult.INVALID_PARAM1),
        ([_at(0, 0, 0, 16)], MissionResult.UNSUPPORTED),
        ([_at(0, 0, 0, FenceCmd.CIRCLE_INCLUSION, 5.0, frame=2)], MissionResult.UNSUPPORTED_FRAME),
        (polygon(SQUARE)[1:] + polygon(SQUARE)[:1], MissionResult.INVALID_SEQUENCE),
    ],
)
def test_bad_fences_are_refused_with_the_field_at_fault(items, result):
    assert check_fence(items).result == result


def test_bad_rally_points_are_refused():
    assert check_rally([rally(0, 1, 1, math.nan)]).result == MissionResult.INVALID_PARAM7
    assert check_rally([circle(0, 0, 0, 5.0)]).result == MissionResult.UNSUPPORTED
    h = Harness()
    assert h.ap.set_rally([rally(0, 1, 1)]) == (MissionResult.ACCEPTED, "")
    result, reason = h.ap.set_rally([rally(0, 1, 1, math.inf)])
    assert result == MissionResult.INVALID_PARAM7 and "altitude" in reason
    assert len(h.ap.rally_items) == 1  # the old ones stay


@pytest.mark.parametrize(
    ("action", "mode"), [(2, FlightMode.HOLD), (3, FlightMode.RTL), (5, FlightMode.LAND)]
)
def test_a_breach_in_the_air_triggers_gf_action(action, mode):
    h = Harness(GF_ACTION=action)
    h.ap.set_fence(polygon(SQUARE))
    h.airborne()
    assert h.ap.status().fence_breach == ""
    h.pos = (60.0, 0.0, -5.0)
    h.tick()
    assert h.ap.mode == mode
    status = h.ap.status()
    assert status.fence_breach == "outside the inclusion fence" and "geofence_breach" in status.failsafe
    texts = [e.text for e in h.ap.events_since(0) if e.kind == EventKind.FAILSAFE]
    assert texts and texts[-1].startswith("Geofence breached: outside the inclusion fence")


def test_warn_only_warns_and_none_ignores_the_fence():
    h = Harness(GF_ACTION=1)
    h.ap.set_fence(polygon(SQUARE))
    h.airborne()
    h.pos = (60.0, 0.0, -5.0)
    h.tick()
    assert h.ap.mode == FlightMode.HOLD and h.ap._climb is None
    assert any(e.text.startswith("Geofence breached") and e.kind == EventKind.WARNING for e in h.ap.events_since(0))
    assert "geofence_breach" not in h.ap.status().failsafe
    h.pos = (0.0, 0.0, -5.0)
    h.tick()
    assert h.ap.events_since(0)[-1].text == "Geofence: back inside"
    h2 = Harness(GF_ACTION=0)
    h2.ap.set_fence(polygon(SQUARE))
    h2.airborne()
    h2.pos = (60.0, 0.0, -5.0)
    h2.tick()
    assert h2.ap.status().fence_breach == "" and not h2.ap.status().fence_enabled


def test_horizontal_and_vertical_limits_count_as_a_breach():
    h = Harness(GF_ACTION=3, GF_MAX_HOR_DIST=30.0, GF_MAX_VER_DIST=20.0)
    h.airborne()
    h.pos = (0.0, 0.0, -25.0)
    h.tick()
    assert h.ap.mode == FlightMode.RTL and "GF_MAX_VER_DIST 20 m" in h.ap.status().fence_breach
    h = Harness(GF_ACTION=2, GF_MAX_HOR_DIST=30.0)
    h.airborne()
    h.pos = (25.0, 25.0, -5.0)
    h.tick()
    assert h.ap.mode == FlightMode.HOLD and "35 m from home, over GF_MAX_HOR_DIST 30 m" in h.ap.status().fence_breach


def test_arming_is_refused_outside_an_inclusion_fence():
    h = Harness()
    h.ap.set_fence(polygon([(10, 10), (10, 20), (20, 20), (20, 10)]))
    h.tick()
    result = h.ap.arm()
    assert not result.accepted and "geofence: outside the inclusion fence" in result.reason
    h.pos = (15.0, 15.0, 0.0)
    h.tick()
    assert h.ap.arm().accepted


def test_rtl_goes_to_the_nearest_rally_point_when_it_is_closer_than_home_and_lands_there():
    h = Harness(RTL_RETURN_ALT=5.0)
    h.ap.set_rally([rally(0, 200, 0), rally(1, 80, 10)])
    h.airborne()
    h.pos = (100.0, 0.0, -5.0)
    h.tick()
    assert h.ap.rtl().accepted
    h.fly_to_goal(4)
    n, e, _ = h.ap.goal.target_ned_m
    assert h.ap.goal.kind.name == "LAND" and math.hypot(n - 80, e - 10) < 1.0
    assert any(e.text == "RTL: to rally point 1, 22 m" for e in h.ap.events_since(0))


def test_rtl_goes_home_when_home_is_nearer_than_every_rally_point():
    h = Harness(RTL_RETURN_ALT=5.0)
    h.ap.set_rally([rally(0, 200, 0)])
    h.airborne()
    h.pos = (30.0, 0.0, -5.0)
    h.tick()
    h.ap.rtl()
    h.fly_to_goal(4)
    n, e, _ = h.ap.goal.target_ned_m
    assert h.ap.goal.kind.name == "LAND" and math.hypot(n, e) < 1.0


def test_a_lost_position_estimate_keeps_the_breach_instead_of_calling_it_over():
    h = Harness(GF_ACTION=1)
    h.ap.set_fence(polygon(SQUARE))
    h.airborne()
    h.pos = (60.0, 0.0, -5.0)
    h.tick()
    h.horiz_valid = False
    h.tick(3)
    assert h.ap.status().fence_breach == "outside the inclusion fence"
    assert not any(e.text == "Geofence: back inside" for e in h.ap.events_since(0))
