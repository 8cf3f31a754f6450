import math

from tests.mavlink.harness import CLIENT_COMP, CLIENT_SYS, Harness, command_long, of_type, waypoint
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.wire import mav

ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM


def _ack(out):
    (ack,) = of_type(out, "COMMAND_ACK")
    return ack


def test_arm_is_acked_to_the_sender_and_a_retransmission_is_acked_identically():
    h = Harness()
    first = _ack(h.send(command_long(ARM, 1.0)))
    again = _ack(h.send(command_long(ARM, 1.0)))
    for ack in (first, again):
        assert ack.command == ARM and ack.result == mav.MAV_RESULT_ACCEPTED
        assert (ack.target_system, ack.target_component) == (CLIENT_SYS, CLIENT_COMP)
        assert ack.get_srcComponent() == 1
    assert h.vehicle.armed


def test_refused_arm_is_temporarily_rejected_with_the_reason_in_statustext():
    h = Harness()
    h.vehicle.prearm_ok = False
    out = h.send(command_long(ARM, 1.0))
    assert _ack(out).result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    (text,) = of_type(h.collect(None) + out, "STATUSTEXT")[:1]
    assert "preflight checks failing" in text.text
    assert not h.vehicle.armed


def test_forced_arm_skips_checks_and_disarm_in_air_needs_force():
    h = Harness()
    h.vehicle.prearm_ok = False
    assert _ack(h.send(command_long(ARM, 1.0, 21196.0))).result == mav.MAV_RESULT_ACCEPTED
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF))
    h.advance(2.0)
    assert _ack(h.send(command_long(ARM, 0.0))).result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert _ack(h.send(command_long(ARM, 0.0, 21196.0))).result == mav.MAV_RESULT_ACCEPTED


def test_arm_with_nan_param1_is_denied_without_raising():
    assert _ack(Harness().send(command_long(ARM))).result == mav.MAV_RESULT_DENIED


def test_takeoff_with_all_params_nan_climbs_to_mis_takeoff_alt():
    h = Harness()
    h.vehicle.params.set("MIS_TAKEOFF_ALT", 8.0)
    h.send(command_long(ARM, 1.0))
    assert _ack(h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF))).result == mav.MAV_RESULT_ACCEPTED
    h.advance(4.0)
    assert h.vehicle.pos[2] == -8.0 or abs(h.vehicle.pos[2] + 8.0) < 0.1
    assert h.vehicle.mode is Px4Mode.AUTO_LOITER


def test_takeoff_p7_is_amsl_above_home_and_relative_below_it():
    h = Harness()
    h.send(command_long(ARM, 1.0))
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 26.0))  # home is 20 m AMSL
    assert abs(h.vehicle.target[2] + 6.0) < 1e-6
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0))  # MAVProxy `takeoff 10`
    assert abs(h.vehicle.target[2] + 10.0) < 1e-6


def test_do_set_mode_rtl_hold_land_switch_modes():
    h = Harness()
    h.send(command_long(ARM, 1.0))
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF))
    h.advance(2.0)
    assert _ack(h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 129.0, 4.0, 3.0))).result == 0
    assert h.vehicle.mode is Px4Mode.AUTO_LOITER
    assert _ack(h.send(command_long(mav.MAV_CMD_NAV_LAND))).result == 0
    assert h.vehicle.mode is Px4Mode.AUTO_LAND


def test_mission_mode_without_a_mission_is_rejected():
    h = Harness()
    ack = _ack(h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0)))
    assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert h.vehicle.mode is Px4Mode.AUTO_LOITER


def test_unsupported_sub_mode_is_temporarily_rejected():
    ack = _ack(Harness().send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 7.0)))
    assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED


def _upload(h, n=3):
    h.send(mav.MAVLink_mission_count_message(1, 1, n, 0))
    for i in range(n):
        h.send(waypoint(i, 10.0 * (i + 1), 0.0))


def test_mission_start_checks_param1_and_ignores_param2():
    h = Harness()
    assert _ack(h.send(command_long(mav.MAV_CMD_MISSION_START, 0.0, 0.0))).result == mav.MAV_RESULT_DENIED
    _upload(h)
    assert _ack(h.send(command_long(mav.MAV_CMD_MISSION_START, 3.0, 0.0))).result == mav.MAV_RESULT_DENIED
    assert _ack(h.send(command_long(mav.MAV_CMD_MISSION_START))).result == mav.MAV_RESULT_DENIED  # NaN
    assert _ack(h.send(command_long(mav.MAV_CMD_MISSION_START, 1.0, 99.0))).result == 0
    assert h.vehicle.mode is Px4Mode.AUTO_MISSION and h.vehicle.armed
    assert h.vehicle.mission_seq == 1


def test_do_set_mission_current_acks_and_announces_mission_current():
    h = Harness()
    _upload(h)
    out = h.send(command_long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 2.0, target=(1, 0)))
    assert [m.get_type() for m in out][:1] == ["COMMAND_ACK"]
    assert _ack(out).result == 0
    assert of_type(h.collect(None) + out, "MISSION_CURRENT")[0].seq == 2
    assert _ack(h.send(command_long(mav.MAV_CMD_DO_SET_MISSION_CURRENT, 5.0))).result == mav.MAV_RESULT_DENIED


def test_unknown_command_is_unsupported():
    ack = _ack(Harness().send(command_long(31337, 1.0)))
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED and ack.command == 31337


def test_command_for_another_system_or_component_is_dropped_and_counted():
    h = Harness()
    assert h.send(command_long(ARM, 1.0, target=(2, 1))) == []
    assert h.send(command_long(ARM, 1.0, target=(1, 100))) == []
    assert h.endpoint.stats.wrong_target == 2
    assert not h.vehicle.armed


def test_command_int_reposition_flies_to_the_point():
    h = Harness()
    h.send(command_long(ARM, 1.0))
    h.send(command_long(mav.MAV_CMD_NAV_TAKEOFF))
    h.advance(2.0)
    cmd = mav.MAVLink_command_int_message(
        1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_DO_REPOSITION, 0, 0,
        -1.0, 1.0, 0.0, math.nan, 320601000, 1187900000, 12.0,
    )  # fmt: skip
    assert _ack(h.send(cmd)).result == 0
    assert abs(h.vehicle.target[0] - 11.132) < 0.01 and abs(h.vehicle.target[2] + 12.0) < 1e-6


def test_change_speed_sets_cruise_speed_and_refuses_out_of_range():
    h = Harness()
    assert _ack(h.send(command_long(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, 3.0, -1.0, 0.0))).result == 0
    assert h.vehicle.params["MPC_XY_CRUISE"] == 3.0
    assert _ack(h.send(command_long(mav.MAV_CMD_DO_CHANGE_SPEED, 1.0, 50.0))).result == mav.MAV_RESULT_DENIED
    assert h.vehicle.params["MPC_XY_CRUISE"] == 3.0


def test_legacy_set_mode_message_switches_mode():
    h = Harness()
    h.send(mav.MAVLink_set_mode_message(1, 1, Px4Mode.AUTO_LAND.custom_mode))
    assert h.vehicle.mode is Px4Mode.AUTO_LAND
