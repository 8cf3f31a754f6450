import math

from tests.mavlink.harness import API, GCS, Harness, command_long, of_type, waypoint
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.wire import mav

COUNT = mav.MAVLink_mission_count_message


def _upload(h: Harness, items, link=API):
    """Answer every MISSION_REQUEST_INT; returns the final MISSION_ACK type."""
    out = h.send(COUNT(1, 1, len(items), 0), link)
    for _ in range(len(items) + 1):
        acks = of_type(out, "MISSION_ACK")
        if acks:
            return acks[0].type
        (req,) = of_type(out, "MISSION_REQUEST_INT")
        out = h.send(items[req.seq], link)
    raise AssertionError("no MISSION_ACK")


def _square(alt=10.0):
    return [waypoint(i, n, e, alt) for i, (n, e) in enumerate([(0, 0), (30, 0), (30, 30), (0, 30)])]


def _old_mission(h):
    assert _upload(h, _square()) == mav.MAV_MISSION_ACCEPTED
    return h.vehicle.mission()


def test_upload_is_driven_by_vehicle_requests_and_ends_with_accepted():
    h = Harness()
    out = h.send(COUNT(1, 1, 4, 0))
    (req,) = of_type(out, "MISSION_REQUEST_INT")
    assert req.seq == 0 and req.mission_type == 0 and req.target_system == 245
    assert _upload(h, _square()) == mav.MAV_MISSION_ACCEPTED
    assert [i.seq for i in h.vehicle.mission()] == [0, 1, 2, 3]
    assert h.vehicle.mission()[1].param2 == 3.0


def test_upload_broadcasts_mission_current_not_started_on_commit():
    h = Harness()
    _upload(h, _square())
    (cur,) = of_type(h.advance(0.05, link=GCS), "MISSION_CURRENT")
    assert (cur.seq, cur.total, cur.mission_state) == (0, 4, 2)


def test_lost_item_is_re_requested_within_250_ms():
    h = Harness()
    h.send(COUNT(1, 1, 4, 0))
    h.send(waypoint(0, 0, 0))  # vehicle now requests 1; we "lose" our answer
    reqs = of_type(h.advance(0.26), "MISSION_REQUEST_INT")
    assert reqs and reqs[0].seq == 1


def test_out_of_order_item_is_ignored_and_repaired_by_the_next_request():
    h = Harness()
    h.send(COUNT(1, 1, 4, 0))
    assert h.send(waypoint(2, 30, 30)) == []
    (req,) = of_type(h.send(waypoint(0, 0, 0)), "MISSION_REQUEST_INT")
    assert req.seq == 1


def test_missing_item_times_out_with_cancelled_ack_and_keeps_old_mission():
    h = Harness()
    old = _old_mission(h)
    h.send(COUNT(1, 1, 4, 0))
    h.send(waypoint(0, 50, 50))
    out = h.advance(5.3)
    assert len(of_type(out, "MISSION_REQUEST_INT")) >= 15  # re-requested every 250 ms
    (ack,) = of_type(out, "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_OPERATION_CANCELLED
    assert h.vehicle.mission() == old
    assert any("timeout" in m.text for m in of_type(out, "STATUSTEXT"))
    assert of_type(h.advance(1.0), "MISSION_REQUEST_INT") == []


def test_item_beyond_count_gets_invalid_sequence_and_keeps_old_mission():
    h = Harness()
    old = _old_mission(h)
    h.send(COUNT(1, 1, 2, 0))
    h.send(waypoint(0, 5, 5))
    (ack,) = of_type(h.send(waypoint(2, 5, 5)), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_INVALID_SEQUENCE
    assert h.vehicle.mission() == old


def test_out_of_range_latitude_is_invalid_param5_and_keeps_old_mission():
    h = Harness()
    old = _old_mission(h)
    items = _square()
    items[2] = waypoint(2, 0, 0, x=950_000_000)
    assert _upload(h, items) == mav.MAV_MISSION_INVALID_PARAM5_X
    assert h.vehicle.mission() == old


def test_unsupported_command_in_upload_is_unsupported_and_keeps_old_mission():
    h = Harness()
    old = _old_mission(h)
    items = _square()
    items[1] = waypoint(1, 0, 0, command=31000)
    assert _upload(h, items) == mav.MAV_MISSION_UNSUPPORTED
    assert h.vehicle.mission() == old


def test_unsupported_frame_is_refused():
    h = Harness()
    items = _square()
    items[0] = waypoint(0, 0, 0, frame=mav.MAV_FRAME_BODY_FRD)
    assert _upload(h, items) == mav.MAV_MISSION_UNSUPPORTED_FRAME


def test_rich_mavsdk_items_are_all_accepted():
    h = Harness()
    nan = math.nan
    items = [
        waypoint(0, 0, 0),
        waypoint(1, 0, 0, frame=2, command=178, param1=1, param2=4.0, param3=-1, param4=0, x=0, y=0, z=nan),
        waypoint(2, 0, 0, frame=2, command=1001, param1=-2, param2=-2, param3=-1, param4=-1, x=0, y=0, z=nan),
        waypoint(3, 0, 0, frame=2, command=1000, param1=-30, param2=0, param3=nan, param4=nan, x=12, y=0, z=0),
        waypoint(4, 0, 0, frame=2, command=93, param1=5, param2=-1, param3=-1, param4=-1, x=0, y=0, z=nan),
        waypoint(5, 0, 0, frame=2, command=2000, param1=0, param2=0, param3=1, param4=0, x=0, y=0, z=nan),
        waypoint(6, 20, 0),
        waypoint(7, 0, 0, frame=2, command=20, param1=nan, param2=nan, param3=nan, param4=nan, x=0, y=0, z=0),
    ]
    assert _upload(h, items) == mav.MAV_MISSION_ACCEPTED
    assert len(h.vehicle.mission()) == 8


def test_too_many_items_gets_no_space():
    h = Harness()
    (ack,) = of_type(h.send(COUNT(1, 1, 10_000, 0)), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_NO_SPACE


def test_second_partner_mid_upload_is_denied_and_first_upload_completes():
    h = Harness()
    items = _square()
    h.send(COUNT(1, 1, 4, 0), API)
    out = h.send(items[0], API)
    refusal = h.send(COUNT(1, 1, 2, 0), GCS)
    (ack,) = of_type(refusal, "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_DENIED
    assert [t.text for t in of_type(refusal, "STATUSTEXT")] == ["mission transfer in progress"]
    for i in range(1, 4):
        out = h.send(items[i], API)
    assert of_type(out, "MISSION_ACK")[0].type == mav.MAV_MISSION_ACCEPTED


def test_partner_cancel_mid_upload_keeps_old_mission():
    h = Harness()
    old = _old_mission(h)
    h.send(COUNT(1, 1, 4, 0))
    h.send(waypoint(0, 9, 9))
    h.send(mav.MAVLink_mission_ack_message(1, 1, mav.MAV_MISSION_OPERATION_CANCELLED, 0))
    assert of_type(h.advance(1.0), "MISSION_REQUEST_INT") == []
    assert h.vehicle.mission() == old


def test_repeated_last_item_after_commit_is_re_acked():
    h = Harness()
    items = _square()
    _upload(h, items)
    (ack,) = of_type(h.send(items[3]), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_ACCEPTED


def test_count_zero_clears_and_clear_all_reports_no_mission():
    h = Harness()
    _old_mission(h)
    (ack,) = of_type(h.send(mav.MAVLink_mission_clear_all_message(1, 1, 0)), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_ACCEPTED
    assert h.vehicle.mission() == ()
    (cur,) = of_type(h.advance(0.05), "MISSION_CURRENT")
    assert cur.total == 65535 and cur.mission_state == 1


def test_download_round_trips_frames_as_sent_and_the_current_flag():
    h = Harness()
    items = _square()
    items[1] = waypoint(1, 30, 0, frame=3)  # QGC's frame: stored and downloaded as 3, not PX4's 6
    _upload(h, items)
    (count,) = of_type(h.send(mav.MAVLink_mission_request_list_message(1, 1, 0)), "MISSION_COUNT")
    assert count.count == 4
    got = []
    for seq in range(4):
        (item,) = of_type(h.send(mav.MAVLink_mission_request_int_message(1, 1, seq, 0)), "MISSION_ITEM_INT")
        got.append(item)
    h.send(mav.MAVLink_mission_ack_message(1, 1, 0, 0))
    assert [i.frame for i in got] == [6, 3, 6, 6]
    assert [i.current for i in got] == [1, 0, 0, 0]
    assert [(i.x, i.y, i.z) for i in got] == [(i.x, i.y, i.z) for i in items]
    (ack,) = of_type(h.send(mav.MAVLink_mission_request_int_message(1, 1, 9, 0)), "MISSION_ACK")
    assert ack.type == mav.MAV_MISSION_INVALID_SEQUENCE


def test_legacy_mission_request_is_answered_with_mission_item_int():
    h = Harness()
    _upload(h, _square())
    out = h.send(mav.MAVLink_mission_request_message(1, 1, 1, 0))
    assert [m.get_type() for m in out] == ["MISSION_ITEM_INT"]


def test_set_current_announces_mission_current_and_refuses_beyond_the_list():
    h = Harness()
    _upload(h, _square())
    (cur,) = of_type(h.send(mav.MAVLink_mission_set_current_message(1, 1, 2)), "MISSION_CURRENT")
    assert cur.seq == 2
    out = h.send(mav.MAVLink_mission_set_current_message(1, 1, 7))
    assert "Not in list" in of_type(out, "STATUSTEXT")[0].text
    assert h.vehicle.mission_seq == 2


def test_flown_mission_reports_each_item_reached_and_complete_state():
    h = Harness()
    _upload(h, _square(alt=0.0))
    h.send(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0))
    assert h.vehicle.mode is Px4Mode.AUTO_MISSION
    out = h.advance(25.0)
    reached = [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")]
    assert sorted(set(reached)) == [0, 1, 2, 3]
    assert reached[: len(set(reached))] != [] and reached.index(3) > reached.index(2)
    assert of_type(out, "MISSION_CURRENT")[-1].mission_state == 5
    assert 2 <= reached.count(3) <= 10  # the last one is repeated at 1 Hz, as PX4 does


def test_failed_upload_mid_flight_leaves_the_old_mission_flying_to_completion():
    h = Harness()
    _upload(h, _square(alt=0.0))
    h.send(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    h.send(command_long(mav.MAV_CMD_DO_SET_MODE, 1.0, 4.0, 4.0))
    h.advance(7.0)  # past the first corner
    items = [waypoint(i, -100.0 * i, 0) for i in range(3)]
    items[2] = waypoint(2, 0, 0, y=2_000_000_000)  # longitude 200 deg
    assert _upload(h, items) == mav.MAV_MISSION_INVALID_PARAM6_Y
    out = h.advance(20.0)
    assert h.vehicle.mode is Px4Mode.AUTO_MISSION
    assert sorted(set(h.vehicle.reached)) == [0, 1, 2, 3]
    assert of_type(out, "MISSION_CURRENT")[-1].mission_state == 5
    assert math.dist(h.vehicle.pos[:2], (0.0, 30.0)) < 3.0  # ended on the old mission's last corner
