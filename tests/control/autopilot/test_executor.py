import math
from dataclasses import replace

import pytest

from vehicle_sim.autopilot.mission import MavCmd, MavFrame, MissionItem, MissionResult
from vehicle_sim.autopilot.status import EventKind, FlightMode, LandedState, MissionState
from vehicle_sim.control.guidance import GoalKind

from tests.control.autopilot.harness import HOME, Harness, latlon


def _wp(seq, n, e, alt=5.0, **kw):
    lat, lon = latlon(n, e)
    return MissionItem.waypoint(seq, lat, lon, alt, **kw)


def _reached(h):
    return [e.seq for e in h.ap.events_since(0) if e.kind == EventKind.ITEM_REACHED]


def _start(h, items):
    h.tick()
    assert h.ap.set_mission(items) == (MissionResult.ACCEPTED, "")
    assert h.ap.start_mission().accepted


def test_mission_from_the_ground_climbs_to_the_higher_of_takeoff_and_first_item_altitude():
    h = Harness(MIS_TAKEOFF_ALT=5.0)
    _start(h, [_wp(0, 30, 0, alt=8.0)])
    assert h.ap.mode == FlightMode.MISSION and h.ap.armed
    assert h.ap.goal.target_ned_m == pytest.approx((0.0, 0.0, -8.0))
    assert h.ap.landed_state == LandedState.TAKEOFF


def test_an_uploaded_home_row_is_reached_at_once_and_its_amsl_altitude_is_not_a_climb_target():
    h = Harness(MIS_TAKEOFF_ALT=5.0)
    lat, lon = latlon(0.0, 0.0)
    home_row = replace(MissionItem.waypoint(0, lat, lon, HOME.alt_amsl_m), frame=MavFrame.GLOBAL)
    _start(h, [home_row, _wp(1, 30, 0, alt=5.0)])
    assert _reached(h) == [0]
    assert h.ap.status().mission_seq == 1
    assert h.ap.goal.target_ned_m == pytest.approx((0.0, 0.0, -5.0))


def test_land_detection_is_off_during_the_initial_climb():
    h = Harness()
    _start(h, [_wp(0, 30, 0)])
    h.thrust = 0.5  # looks landed: still, low thrust, near the ground
    h.tick(30)
    assert h.ap.in_air and h.ap.armed


def test_waypoint_is_reached_inside_the_radius_and_within_1_m_altitude():
    h = Harness()
    _start(h, [_wp(0, 30, 0), _wp(1, 30, 30)])
    h.fly_to_goal()  # climb done
    h.pos = (27.5, 0.0, -5.0)  # 2.5 m short, inside 3 m
    h.tick()
    assert _reached(h) == [0]
    assert h.ap.status().mission_seq == 1


def test_waypoint_outside_radius_or_altitude_is_not_reached():
    h = Harness()
    _start(h, [_wp(0, 30, 0), _wp(1, 30, 30)])
    h.fly_to_goal()
    h.pos = (26.5, 0.0, -5.0)
    h.tick()
    h.pos = (30.0, 0.0, -6.5)
    h.tick()
    assert _reached(h) == []


def test_item_already_inside_its_radius_is_reached_at_once():
    h = Harness()
    _start(h, [_wp(0, 1, 0), _wp(1, 2, 0), _wp(2, 30, 0)])
    h.fly_to_goal()
    assert _reached(h) == [0, 1]
    assert h.ap.goal.target_ned_m[0] == pytest.approx(30.0, abs=0.02)


def test_hold_time_is_waited_after_arrival():
    h = Harness()
    _start(h, [_wp(0, 30, 0, hold_s=2.0), _wp(1, 30, 30)])
    h.fly_to_goal(2)
    assert _reached(h) == [0] and h.ap.status().mission_seq == 0
    h.tick(20)
    assert h.ap.status().mission_seq == 1


def test_item_acceptance_radius_overrides_nav_acc_rad():
    h = Harness()
    _start(h, [_wp(0, 30, 0, acceptance_radius_m=1.0), _wp(1, 30, 30)])
    h.fly_to_goal()
    h.pos = (28.5, 0.0, -5.0)
    h.tick()
    assert _reached(h) == []


def test_waypoint_yaw_is_passed_to_guidance():
    h = Harness()
    _start(h, [_wp(0, 30, 0, yaw_deg=90.0)])
    h.fly_to_goal()
    assert h.ap.goal.yaw_rad == pytest.approx(math.pi / 2)


def test_mission_finishes_complete_and_holds_at_the_last_item():
    h = Harness()
    _start(h, [_wp(0, 30, 0), _wp(1, 30, 30)])
    h.fly_to_goal(4)
    status = h.ap.status()
    assert status.mission_state == MissionState.COMPLETE
    assert status.mode == FlightMode.MISSION
    assert EventKind.MISSION_FINISHED in h.kinds()
    assert h.ap.goal.kind == GoalKind.FLY and h.ap.goal.target_ned_m[:2] == pytest.approx((30, 30), abs=0.02)


def test_rtl_after_mission_when_set():
    h = Harness(MIS_RTL_AFTER=1)
    _start(h, [_wp(0, 30, 0)])
    h.fly_to_goal(3)
    assert h.ap.mode == FlightMode.RTL


def test_skipped_and_speed_items_advance_without_flying():
    h = Harness()
    items = [
        MissionItem(0, MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, 1, 1, 1.0, 1.2, -1.0, 0.0),
        MissionItem(1, MavFrame.MISSION, MavCmd.DO_GIMBAL_MANAGER_PITCHYAW, 0, 1, -30, 0, math.nan, math.nan),
        MissionItem(2, MavFrame.MISSION, MavCmd.IMAGE_START_CAPTURE, 0, 1, 0, 0, 1, 0),
        _wp(3, 30, 0),
    ]
    _start(h, items)
    h.fly_to_goal()
    assert h.ap.status().mission_seq == 3
    assert h.ap.goal.speed_xy_mps == pytest.approx(1.2)


def test_nav_delay_waits_in_place():
    h = Harness()
    items = [_wp(0, 10, 0), MissionItem(1, MavFrame.MISSION, MavCmd.NAV_DELAY, 0, 1, 3.0, -1, -1, -1), _wp(2, 30, 0)]
    _start(h, items)
    h.fly_to_goal(2)
    assert h.ap.status().mission_seq == 1
    assert h.ap.goal.target_ned_m[0] == pytest.approx(10.0, abs=0.02)
    h.tick(31)
    assert h.ap.status().mission_seq == 2


def test_nav_land_lands_at_its_point_and_finishes():
    h = Harness()
    lat, lon = latlon(30, 0)
    land = MissionItem(1, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_LAND, 0, 1, math.nan, math.nan,
                       math.nan, math.nan, round(lat * 1e7), round(lon * 1e7), 0.0)
    _start(h, [_wp(0, 30, 0), land])
    h.fly_to_goal(3)
    assert h.ap.goal.kind == GoalKind.LAND
    h.pos = (30.0, 0.0, 0.0)
    h.thrust = 0.6
    h.tick(15)
    assert _reached(h) == [0, 1]
    assert h.ap.status().mission_state == MissionState.COMPLETE
    h.tick(25)
    assert not h.ap.armed


def test_return_to_launch_item_hands_over_to_rtl():
    h = Harness()
    rtl = MissionItem(1, MavFrame.MISSION, MavCmd.NAV_RETURN_TO_LAUNCH, 0, 1, math.nan, math.nan, math.nan, math.nan)
    _start(h, [_wp(0, 30, 0), rtl])
    h.fly_to_goal(3)
    assert h.ap.mode == FlightMode.RTL
    assert _reached(h) == [0, 1]


def test_set_current_jumps_without_changing_mode():
    h = Harness()
    h.airborne()
    h.ap.set_mission([_wp(0, 30, 0), _wp(1, 30, 30)])
    assert h.ap.set_current(1).accepted
    assert h.ap.mode == FlightMode.HOLD and h.ap.status().mission_seq == 1
    assert not h.ap.set_current(5).accepted


def test_leaving_mission_pauses_and_resuming_continues_the_current_item():
    h = Harness()
    _start(h, [_wp(0, 30, 0), _wp(1, 30, 30)])
    h.fly_to_goal()
    h.ap.hold()
    assert h.ap.status().mission_state == MissionState.PAUSED
    h.ap.set_mode(FlightMode.MISSION)
    assert h.ap.goal.target_ned_m[0] == pytest.approx(30.0, abs=0.02)


def test_a_refused_upload_keeps_the_old_mission():
    h = Harness()
    h.ap.set_mission([_wp(0, 30, 0)])
    result, reason = h.ap.set_mission([MissionItem.waypoint(0, 95.0, 0.0, 5.0)])
    assert result == MissionResult.INVALID_PARAM5_X and "latitude" in reason
    assert len(h.ap.mission.items) == 1


def test_mission_needs_a_global_position():
    h = Harness(COM_ARM_WO_GPS=1)
    h.origin = False
    h.gps = False
    h.ap.set_mission([_wp(0, 30, 0)])
    h.tick()
    result = h.ap.start_mission()
    assert not result.accepted and "global position" in result.reason


def test_a_repeated_mission_start_does_not_cut_the_initial_climb():
    h = Harness()
    _start(h, [_wp(0, 30, 0)])
    h.tick()
    assert h.ap.start_mission().accepted
    assert h.ap.goal.target_ned_m[:2] == pytest.approx((0.0, 0.0))
    assert h.ap.landed_state == LandedState.TAKEOFF
