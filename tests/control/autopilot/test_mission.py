import math

import pytest

from vehicle_sim.autopilot.mission import (
    MavCmd,
    MavFrame,
    MissionItem,
    MissionResult,
    check_item,
    check_mission,
)

LAT, LON = 32.06, 118.79


def _wp(seq=0, **kw):
    return MissionItem.waypoint(seq, LAT, LON, 5.0, **kw)


def test_a_plain_waypoint_mission_passes():
    assert check_mission([_wp(0), _wp(1), _wp(2)]) is None


def test_nan_altitude_is_refused_with_invalid_param7():
    item = MissionItem.waypoint(0, LAT, LON, math.nan)
    problem = check_item(item)
    assert problem.result == MissionResult.INVALID_PARAM7
    assert "altitude" in problem.reason


def test_latitude_out_of_range_is_refused():
    item = MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT, x=int(95e7), y=int(LON * 1e7), z=5.0)
    problem = check_item(item)
    assert problem.result == MissionResult.INVALID_PARAM5_X
    assert "latitude" in problem.reason


def test_unsupported_command_is_refused():
    item = MissionItem(0, MavFrame.MISSION, 31000)
    problem = check_item(item)
    assert problem.result == MissionResult.UNSUPPORTED
    assert "31000" in problem.reason


def test_position_item_in_a_local_frame_is_refused():
    item = MissionItem(0, 1, MavCmd.NAV_WAYPOINT, x=1, y=1, z=5.0)
    assert check_item(item).result == MissionResult.UNSUPPORTED_FRAME


def test_infinite_hold_time_is_refused_but_nan_radius_means_default():
    assert check_item(_wp(hold_s=math.inf)).result == MissionResult.INVALID_PARAM1
    assert check_item(_wp(acceptance_radius_m=math.nan)) is None


def test_items_mavsdk_emits_are_accepted():
    items = [
        MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_TAKEOFF, 1, 1, math.nan, math.nan,
                    math.nan, math.nan, int(LAT * 1e7), int(LON * 1e7), 5.0),
        MissionItem(1, MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, 0, 1, 1.0, 2.0, -1.0, 0.0, 0, 0, math.nan),
        MissionItem(2, MavFrame.MISSION, MavCmd.DO_GIMBAL_MANAGER_CONFIGURE, 0, 1, -2, -2, -1, -1),
        MissionItem(3, MavFrame.MISSION, MavCmd.NAV_DELAY, 0, 1, 3.0, -1, -1, -1),
        MissionItem(4, MavFrame.MISSION, MavCmd.IMAGE_START_CAPTURE, 0, 1, 0, 0, 1, 0),
        MissionItem(5, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_LAND, 0, 1, math.nan, math.nan,
                    math.nan, math.nan, int(LAT * 1e7), int(LON * 1e7), 0.0),
        MissionItem(6, MavFrame.MISSION, MavCmd.NAV_RETURN_TO_LAUNCH, 0, 1, math.nan, math.nan,
                    math.nan, math.nan),
    ]
    assert check_mission(items) is None


def test_sequence_gaps_are_refused():
    problem = check_mission([_wp(0), _wp(2)])
    assert problem.result == MissionResult.INVALID_SEQUENCE


def test_fence_items_are_not_a_mission():
    item = MissionItem(0, MavFrame.GLOBAL_INT, 5001, mission_type=1)
    assert check_item(item).result == MissionResult.UNSUPPORTED


def test_a_takeoff_item_without_altitude_climbs_to_mis_takeoff_alt():
    from tests.control.autopilot.harness import Harness

    h = Harness(MIS_TAKEOFF_ALT=7.0)
    h.tick()
    takeoff = MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_TAKEOFF, z=math.nan)
    assert check_item(takeoff) is None
    home_d = h.ap.item_to_ned(MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_TAKEOFF, z=0.0))[2]
    assert h.ap.item_to_ned(takeoff)[2] == pytest.approx(home_d - 7.0)
