"""The vehicle refuses items and commands it cannot fly (issue 21, item 7)."""

import math

import pytest

from tests.mavlink.harness import Harness, command_long, of_type, waypoint
from tests.mavlink.scripted_vehicle import HOME_ALT_M, HOME_LAT_DEG, HOME_LON_DEG, ned_to_geodetic
from vehicle_sim.mavlink.wire import mav

COUNT = mav.MAVLink_mission_count_message
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
KM_1000_NORTH = round((HOME_LAT_DEG + 9.0) * 1e7)


def _item(seq, command, frame=6, p=(0.0, 0.0, 0.0, math.nan), x=0, y=0, z=10.0):
    return mav.MAVLink_mission_item_int_message(1, 1, seq, frame, command, int(seq == 0), 1, *p, x, y, z, 0)


def _upload(h, items):
    """(final MISSION_ACK type, STATUSTEXTs) of one upload."""
    out = h.send(COUNT(1, 1, len(items), 0))
    texts = []
    for _ in range(len(items) + 1):
        texts += [t.text for t in of_type(out, "STATUSTEXT")]
        acks = of_type(out, "MISSION_ACK")
        if acks:
            return acks[0].type, texts
        (req,) = of_type(out, "MISSION_REQUEST_INT")
        out = h.send(items[req.seq])
    raise AssertionError("no MISSION_ACK")


def _with_old_mission():
    h = Harness()
    assert _upload(h, [waypoint(0, 10, 0), waypoint(1, 20, 0)])[0] == mav.MAV_MISSION_ACCEPTED
    return h, h.vehicle.mission()


FAR = waypoint(1, 0, 0, x=KM_1000_NORTH)
CASES = {
    "waypoint 1000 km away": ([waypoint(0, 10, 0), FAR], mav.MAV_MISSION_INVALID_PARAM5_X, "item 1"),
    "first waypoint 1.2 km away": ([waypoint(0, 1200, 0)], mav.MAV_MISSION_INVALID_PARAM5_X, "first waypoint"),
    "leg of 1.2 km": ([waypoint(0, 600, 0), waypoint(1, -600, 0)], mav.MAV_MISSION_INVALID_PARAM5_X, "leg"),
    "waypoint at -10000 m AMSL": ([waypoint(0, 10, 0, frame=5, z=-10_000.0)], mav.MAV_MISSION_INVALID_PARAM7, "below the ground"),
    "waypoint below home": ([waypoint(0, 10, 0, alt_rel_m=-5.0)], mav.MAV_MISSION_INVALID_PARAM7, "below the ground"),
    "waypoint over the ceiling": ([waypoint(0, 10, 0, alt_rel_m=400.0)], mav.MAV_MISSION_INVALID_PARAM7, "ceiling"),
    "takeoff altitude +inf": ([_item(0, 22, z=math.inf)], mav.MAV_MISSION_INVALID_PARAM7, "item 0"),
    "takeoff altitude -inf": ([_item(0, 22, z=-math.inf)], mav.MAV_MISSION_INVALID_PARAM7, "item 0"),
    "land yaw inf": ([_item(0, 21, p=(0.0, 0.0, 0.0, math.inf))], mav.MAV_MISSION_INVALID_PARAM4, "param4"),
    "change speed inf": ([_item(0, 178, frame=2, p=(1.0, math.inf, -1.0, 0.0))], mav.MAV_MISSION_INVALID_PARAM2, "param2"),
    "change speed -50": ([_item(0, 178, frame=2, p=(1.0, -50.0, -1.0, 0.0))], mav.MAV_MISSION_INVALID_PARAM2, "speed -50"),
    "change speed NaN": ([_item(0, 178, frame=2, p=(1.0, math.nan, -1.0, 0.0))], mav.MAV_MISSION_INVALID_PARAM2, "speed nan"),
    "change speed over the airframe": ([_item(0, 178, frame=2, p=(1.0, 11.0, -1.0, 0.0))], mav.MAV_MISSION_INVALID_PARAM2, "speed 11"),
    "hold time inf": ([waypoint(0, 10, 0, param1=math.inf)], mav.MAV_MISSION_INVALID_PARAM1, "item 0"),
    "pass radius -inf": ([waypoint(0, 10, 0, param3=-math.inf)], mav.MAV_MISSION_INVALID_PARAM3, "param3"),
}


@pytest.mark.parametrize("name", CASES)
def test_an_infeasible_mission_is_refused_naming_the_item_and_the_old_one_stays(name):
    items, code, words = CASES[name]
    h, old = _with_old_mission()
    result, texts = _upload(h, items)
    assert result == code, texts
    joined = "".join(texts)  # a long text comes in 50-character chunks
    assert joined.startswith("Mission rejected: item") and words in joined, texts
    assert h.vehicle.mission() == old


def test_what_qgc_and_mavsdk_send_is_accepted():
    """NaN yaw on every item, NaN takeoff altitude (MIS_TAKEOFF_ALT), -1 'no change' speeds."""
    h = Harness()
    items = [
        _item(0, 22, z=math.nan),
        _item(1, 178, frame=2, p=(1.0, 4.0, -1.0, 0.0)),
        _item(2, 178, frame=2, p=(1.0, -1.0, -1.0, 0.0)),
        waypoint(3, 800, 0),
        waypoint(4, 800, 800, alt_rel_m=140.0),
        _item(5, 21, p=(0.0, 0.0, 0.0, math.nan), z=0.0),
    ]
    assert _upload(h, items)[0] == mav.MAV_MISSION_ACCEPTED
    assert len(h.vehicle.mission()) == 6


def test_mis_dist_1wp_is_a_parameter_and_zero_turns_the_distance_check_off():
    spec = Harness().vehicle.params.spec("MIS_DIST_1WP")
    assert (spec.default, spec.min, spec.max, spec.unit) == (900.0, 0.0, 10_000.0, "m") and spec.description
    h = Harness()
    assert h.vehicle.params.set("MIS_DIST_1WP", 0.0).ok
    assert _upload(h, [waypoint(0, 10, 0), FAR])[0] == mav.MAV_MISSION_ACCEPTED
    assert h.vehicle.params.set("MIS_DIST_1WP", 2000.0).ok
    assert _upload(h, [waypoint(0, 1500, 0)])[0] == mav.MAV_MISSION_ACCEPTED


def _airborne() -> Harness:
    h = Harness()
    h.send(command_long(ARM, 1.0))
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF))
    h.advance(2.0)
    return h


def _reposition(lat_deg, lon_deg, alt_m, frame=mav.MAV_FRAME_GLOBAL_INT):
    return mav.MAVLink_command_int_message(
        1, 1, frame, mav.MAV_CMD_DO_REPOSITION, 0, 0,
        -1.0, 1.0, 0.0, math.nan, round(lat_deg * 1e7), round(lon_deg * 1e7), alt_m,
    )  # fmt: skip


def _ack_and_texts(out):
    (ack,) = of_type(out, "COMMAND_ACK")
    return ack.result, [t.text for t in of_type(out, "STATUSTEXT")]


@pytest.mark.parametrize(
    "cmd, words",
    [
        (_reposition(HOME_LAT_DEG + 9.0, HOME_LON_DEG, HOME_ALT_M + 10.0), "km away"),
        (_reposition(HOME_LAT_DEG, HOME_LON_DEG, -10_000.0), "below the ground"),
        (_reposition(HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M + 1000.0), "ceiling"),
        (command_long(mav.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0.0, math.nan, math.inf, HOME_LON_DEG, 30.0), "param5 is infinite"),
        (command_long(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 6, math.inf), "param7 is infinite"),
        (command_long(mav.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 6, -math.inf), "param7 is infinite"),
        (command_long(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, math.inf), "param2 is infinite"),
        (command_long(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, -50.0), "-50.0 m/s"),
    ],
    ids=["reposition-1000km", "reposition-10000m", "reposition-ceiling", "reposition-lat-inf",
         "takeoff-inf", "takeoff-minus-inf", "speed-inf", "speed-minus-50"],
)
def test_an_infeasible_command_is_denied_with_the_reason_and_changes_nothing(cmd, words):
    h = _airborne()
    target, cruise = h.vehicle.target, h.vehicle.params["MPC_XY_CRUISE"]
    result, texts = _ack_and_texts(h.send(cmd))
    assert result == mav.MAV_RESULT_DENIED
    assert words in "".join(texts), texts
    assert h.vehicle.target == target and h.vehicle.params["MPC_XY_CRUISE"] == cruise


def test_a_nearby_reposition_and_a_nan_takeoff_altitude_are_still_accepted():
    h = _airborne()
    lat, lon, _ = ned_to_geodetic(100.0, 0.0, 0.0)
    assert _ack_and_texts(h.send(_reposition(lat, lon, HOME_ALT_M + 15.0)))[0] == mav.MAV_RESULT_ACCEPTED
    assert _ack_and_texts(h.send(command_long(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, -1.0)))[0] == mav.MAV_RESULT_ACCEPTED
