"""Mission transfer state machines on a fake clock: retries, timeouts, sequence, NACKs."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import MavFrame, MissionItem, MissionType, waypoint
from groundnav.protocol.mission import (
    INT32_UNSET,
    MissionClear,
    MissionDownload,
    MissionSetCurrent,
    MissionUpload,
    TransferStatus,
    decode_item,
    drive,
    encode_item,
    mission_result_name,
)
from groundnav.protocol.mission_server import MissionServer
from tests.groundnav.mission_harness import GCS_SYSTEM, from_gcs, from_vehicle

ITEMS = [waypoint(47.3977419 + i * 1e-4, 8.5455938, 10.0 + i) for i in range(3)]


def request(seq, mission_type=0, legacy=False, **src):
    cls = mavlink.MAVLink_mission_request_message if legacy else mavlink.MAVLink_mission_request_int_message
    return from_vehicle(cls(GCS_SYSTEM, 190, seq, mission_type), **src)


def ack(result, mission_type=0, **src):
    return from_vehicle(mavlink.MAVLink_mission_ack_message(GCS_SYSTEM, 190, result, mission_type), **src)


def count(n, mission_type=0):
    return from_vehicle(mavlink.MAVLink_mission_count_message(GCS_SYSTEM, 190, n, mission_type))


def item_msg(item, seq, mission_type=0):
    return from_vehicle(encode_item(item, seq, GCS_SYSTEM, 190, mission_type))


def current(seq, total):
    return from_vehicle(mavlink.MAVLink_mission_current_message(seq, total))


def types(msgs):
    return [m.get_type() for m in msgs]


# ---------------------------------------------------------------- upload


def test_upload_starts_with_mission_count():
    up = MissionUpload(ITEMS, target_system=1, target_component=1, mission_type=MissionType.FENCE)
    (msg,) = up.start(0.0)
    assert msg.get_type() == "MISSION_COUNT"
    assert (msg.target_system, msg.target_component, msg.count, msg.mission_type) == (1, 1, 3, 1)
    assert not up.done and up.result is None


def test_upload_answers_each_request_with_the_item_in_dege7():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    (out,) = up.on_message(request(1), 0.1)
    assert out.get_type() == "MISSION_ITEM_INT"
    assert (out.seq, out.frame, out.command, out.x, out.y) == (1, 3, 16, 473978419, 85455938)
    assert (out.param2, out.z) == (3.0, 11.0) and math.isnan(out.param4)
    assert decode_item(from_gcs(out)) == ITEMS[1]


def test_upload_answers_legacy_mission_request_with_a_float_item():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    (out,) = up.on_message(request(2, legacy=True), 0.1)
    assert out.get_type() == "MISSION_ITEM"
    assert out.seq == 2 and out.x == pytest.approx(47.3979419) and out.z == 12.0


def test_upload_completes_on_accepted_ack_after_the_last_item():
    progress = []
    up = MissionUpload(ITEMS, on_progress=lambda done, total: progress.append((done, total)))
    up.start(0.0)
    for seq in range(3):
        up.on_message(request(seq), 0.1 * (seq + 1))
    assert not up.done
    assert up.on_message(ack(0), 0.5) == []
    assert up.result.ok and up.result.status is TransferStatus.ACCEPTED
    assert up.result.mission_result == 0
    assert progress == [(0, 3), (1, 3), (2, 3), (3, 3)]


def test_upload_resends_count_after_timeout():
    up = MissionUpload(ITEMS, resend_interval_s=0.25)
    up.start(0.0)
    assert up.on_tick(0.2) == []
    assert types(up.on_tick(0.25)) == ["MISSION_COUNT"]
    assert up.on_tick(0.3) == []
    assert types(up.on_tick(0.5)) == ["MISSION_COUNT"]
    assert up.resends == 2


def test_upload_times_out_when_no_request_comes():
    up = MissionUpload(ITEMS, item_timeout_s=5.0)
    up.start(0.0)
    t = 0.0
    while not up.done:
        t += 0.05
        up.on_tick(t)
    assert t == pytest.approx(5.0, abs=0.06)
    assert up.result.status is TransferStatus.TIMEOUT and up.result.mission_result is None
    assert "no request for item 0" in up.result.detail
    assert up.resends >= 15  # not a small fixed count: resends until the deadline


def test_upload_resends_the_last_item_when_the_next_request_is_late():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    (first,) = up.on_message(request(0), 0.1)
    (again,) = up.on_tick(0.36)
    assert again is first and again.seq == 0


def test_upload_deadline_is_per_item_not_per_transfer():
    up = MissionUpload(ITEMS, item_timeout_s=5.0)
    up.start(0.0)
    for seq, t in enumerate((4.0, 8.0, 12.0)):
        up.on_tick(t - 0.01)
        assert not up.done
        up.on_message(request(seq), t)
    up.on_message(ack(0), 16.0)
    assert up.result.ok


def test_repeated_requests_for_the_same_item_are_not_progress():
    up = MissionUpload(ITEMS, item_timeout_s=5.0)
    up.start(0.0)
    up.on_message(request(0), 1.0)
    for t in (2.0, 3.0, 4.0, 5.0, 5.9):
        up.on_message(request(0), t)
        up.on_tick(t)
    assert not up.done
    up.on_tick(6.0)
    assert up.result.status is TransferStatus.TIMEOUT
    assert "after item 0 of 3" in up.result.detail


def test_upload_answers_an_earlier_request_again():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(request(0), 0.1)
    up.on_message(request(1), 0.2)
    (out,) = up.on_message(request(0), 0.3)
    assert out.seq == 0


def test_upload_ignores_a_request_beyond_the_mission():
    up = MissionUpload(ITEMS, item_timeout_s=1.0)
    up.start(0.0)
    assert up.on_message(request(3), 0.1) == []
    up.on_tick(1.0)
    assert up.result.status is TransferStatus.TIMEOUT
    assert "requested item 3 of a 3-item mission" in up.result.detail


NACKS = [code for code in range(1, 16) if code != mavlink.MAV_MISSION_INVALID_SEQUENCE]


@pytest.mark.parametrize("code", NACKS)
def test_upload_reports_the_vehicle_nack_verbatim(code):
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(request(0), 0.1)
    up.on_message(ack(code), 0.2)
    res = up.result
    assert res.status is TransferStatus.REJECTED and res.mission_result == code
    assert mission_result_name(code) in res.detail and f"({code})" in res.detail
    assert up.on_tick(1.0) == []


def test_no_space_nack_on_count_ends_the_upload():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(ack(mavlink.MAV_MISSION_NO_SPACE), 0.1)
    assert up.result.mission_result == 4
    assert str(up.result) == "rejected: vehicle answered MAV_MISSION_NO_SPACE (4) to MISSION_COUNT"


def test_invalid_sequence_nack_does_not_end_the_upload():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(request(0), 0.1)
    up.on_message(ack(mavlink.MAV_MISSION_INVALID_SEQUENCE), 0.2)
    assert not up.done
    for seq in (1, 2):
        up.on_message(request(seq), 0.3)
    up.on_message(ack(0), 0.4)
    assert up.result.ok


def test_accepted_before_the_last_item_is_a_protocol_error():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(request(0), 0.1)
    up.on_message(ack(0), 0.2)
    assert up.result.status is TransferStatus.PROTOCOL_ERROR and up.result.mission_result == 0


def test_empty_upload_is_a_clear():
    up = MissionUpload([])
    (msg,) = up.start(0.0)
    assert msg.count == 0
    up.on_message(ack(0), 0.1)
    assert up.result.ok


@pytest.mark.parametrize("foreign", ["other_system", "other_component", "other_type", "other_gcs"])
def test_upload_ignores_messages_not_meant_for_it(foreign):
    up = MissionUpload(ITEMS, own_system=GCS_SYSTEM)
    up.start(0.0)
    msg = {
        "other_system": request(0, system=2),
        "other_component": request(0, component=154),
        "other_type": request(0, mission_type=2),
        "other_gcs": from_vehicle(mavlink.MAVLink_mission_request_int_message(254, 190, 0, 0)),
    }[foreign]
    assert up.on_message(msg, 0.1) == []
    assert up.on_message(ack(4, system=2), 0.1) == []
    assert not up.done


def test_target_component_zero_accepts_any_component():
    up = MissionUpload(ITEMS, target_component=0)
    up.start(0.0)
    assert types(up.on_message(request(0, component=154), 0.1)) == ["MISSION_ITEM_INT"]


def test_cancel_tells_the_vehicle_and_ends():
    up = MissionUpload(ITEMS)
    up.start(0.0)
    up.on_message(request(0), 0.1)
    (msg,) = up.cancel(0.2)
    assert msg.get_type() == "MISSION_ACK" and msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert up.result.status is TransferStatus.CANCELLED
    assert up.on_message(request(1), 0.3) == [] and up.on_tick(9.0) == []
    assert up.cancel(0.4) == []


def test_messages_before_start_are_ignored_and_start_runs_once():
    up = MissionUpload(ITEMS)
    assert up.on_message(request(0), 0.0) == [] and up.on_tick(10.0) == []
    up.start(0.0)
    with pytest.raises(RuntimeError):
        up.start(0.1)


def test_items_that_cannot_be_encoded_are_refused_up_front():
    with pytest.raises(ValueError, match="item 1, lat_deg"):
        MissionUpload([ITEMS[0], waypoint(400.0, 8.0, 10.0)])
    with pytest.raises(ValueError):
        MissionUpload(ITEMS, resend_interval_s=0.0)


def test_unset_xy_travel_as_int32_max_and_local_frames_scale_by_1e4():
    speed = MissionItem(command=178, frame=MavFrame.MISSION, param1=1, param2=5, lat_deg=math.nan, lon_deg=3)
    msg = encode_item(speed, 0, 1, 1)
    assert (msg.x, msg.y) == (INT32_UNSET, 3)
    assert decode_item(from_gcs(msg)) == speed
    local = MissionItem(command=16, frame=MavFrame.LOCAL_NED, param2=3, lat_deg=12.3456, lon_deg=-7.5, alt_m=-5)
    msg = encode_item(local, 0, 1, 1)
    assert (msg.x, msg.y) == (123456, -75000)
    assert decode_item(from_gcs(msg)) == local


# ---------------------------------------------------------------- download


def test_download_requests_list_then_each_item_then_acks():
    progress = []
    dl = MissionDownload(on_progress=lambda d, n: progress.append((d, n)))
    (first,) = dl.start(0.0)
    assert first.get_type() == "MISSION_REQUEST_LIST"
    (req,) = dl.on_message(count(3), 0.1)
    assert (req.get_type(), req.seq) == ("MISSION_REQUEST_INT", 0)
    for seq in range(3):
        out = dl.on_message(item_msg(ITEMS[seq], seq), 0.2 + seq * 0.1)
    (final,) = out
    assert final.get_type() == "MISSION_ACK" and final.type == 0
    assert dl.result.ok and dl.items == tuple(ITEMS)
    assert progress == [(0, 3), (1, 3), (2, 3), (3, 3)]


def test_download_of_an_empty_mission_acks_at_once():
    dl = MissionDownload()
    dl.start(0.0)
    (final,) = dl.on_message(count(0), 0.1)
    assert final.get_type() == "MISSION_ACK" and dl.result.ok and dl.items == ()


def test_download_resends_request_list_then_the_missing_item():
    dl = MissionDownload()
    dl.start(0.0)
    assert types(dl.on_tick(0.25)) == ["MISSION_REQUEST_LIST"]
    dl.on_message(count(3), 0.3)
    dl.on_message(item_msg(ITEMS[0], 0), 0.4)
    (again,) = dl.on_tick(0.65)
    assert (again.get_type(), again.seq) == ("MISSION_REQUEST_INT", 1)


def test_download_ignores_out_of_order_and_duplicate_items():
    dl = MissionDownload()
    dl.start(0.0)
    dl.on_message(count(3), 0.1)
    assert dl.on_message(item_msg(ITEMS[1], 1), 0.2) == []
    dl.on_message(item_msg(ITEMS[0], 0), 0.3)
    assert dl.on_message(item_msg(ITEMS[0], 0), 0.4) == []
    assert dl.items == (ITEMS[0],)


def test_download_ignores_a_repeated_count_and_adopts_a_changed_one_before_items():
    dl = MissionDownload()
    dl.start(0.0)
    dl.on_message(count(3), 0.1)
    assert dl.on_message(count(3), 0.2) == []
    (req,) = dl.on_message(count(2), 0.3)
    assert dl.count == 2 and req.seq == 0
    dl.on_message(item_msg(ITEMS[0], 0), 0.4)
    assert dl.on_message(count(5), 0.5) == [] and dl.count == 2


def test_download_accepts_legacy_float_items():
    dl = MissionDownload()
    dl.start(0.0)
    dl.on_message(count(1), 0.1)
    legacy = from_vehicle(mavlink.MAVLink_mission_item_message(
        GCS_SYSTEM, 190, 0, 3, 16, 1, 1, 0, 3, 0, 0, 47.25, 8.5, 10.0, 0))
    dl.on_message(legacy, 0.2)
    assert dl.result.ok
    assert (dl.items[0].lat_deg, dl.items[0].lon_deg, dl.items[0].current) == (47.25, 8.5, True)


@pytest.mark.parametrize("code", [1, 5, 14])
def test_download_reports_a_nack_verbatim(code):
    dl = MissionDownload()
    dl.start(0.0)
    dl.on_message(count(3), 0.1)
    dl.on_message(ack(code), 0.2)
    assert dl.result.status is TransferStatus.REJECTED and dl.result.mission_result == code


def test_download_timeouts_say_what_was_missing():
    dl = MissionDownload(item_timeout_s=2.0)
    dl.start(0.0)
    dl.on_tick(2.0)
    assert "no MISSION_COUNT" in dl.result.detail
    dl = MissionDownload(item_timeout_s=2.0)
    dl.start(0.0)
    dl.on_message(count(3), 0.5)
    dl.on_message(item_msg(ITEMS[0], 0), 1.0)
    dl.on_tick(2.9)
    assert not dl.done
    dl.on_tick(3.0)
    assert dl.result.status is TransferStatus.TIMEOUT and "item 1 of 3" in dl.result.detail


def test_download_cancel_sends_cancelled_ack():
    dl = MissionDownload()
    dl.start(0.0)
    (msg,) = dl.cancel(0.1)
    assert msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
    assert dl.result.status is TransferStatus.CANCELLED


# ---------------------------------------------------------------- clear, set current


def test_clear_resends_until_acked():
    cl = MissionClear()
    (msg,) = cl.start(0.0)
    assert msg.get_type() == "MISSION_CLEAR_ALL" and msg.mission_type == 0
    assert types(cl.on_tick(0.3)) == ["MISSION_CLEAR_ALL"]
    cl.on_message(ack(0), 0.4)
    assert cl.result.ok


def test_clear_reports_nack_and_timeout():
    cl = MissionClear()
    cl.start(0.0)
    cl.on_message(ack(mavlink.MAV_MISSION_DENIED), 0.1)
    assert cl.result.mission_result == 14 and "MAV_MISSION_DENIED" in cl.result.detail
    cl = MissionClear(item_timeout_s=1.0)
    cl.start(0.0)
    cl.on_tick(1.0)
    assert cl.result.status is TransferStatus.TIMEOUT


def test_clear_all_accepts_the_ack_of_any_type_but_clear_mission_does_not():
    cl = MissionClear(mission_type=MissionType.ALL)
    cl.start(0.0)
    cl.on_message(ack(0, mission_type=0), 0.1)
    assert cl.result.ok
    cl = MissionClear(mission_type=MissionType.MISSION)
    cl.start(0.0)
    cl.on_message(ack(0, mission_type=1), 0.1)
    assert not cl.done


def test_set_current_waits_for_mission_current_with_that_seq():
    sc = MissionSetCurrent(2)
    (msg,) = sc.start(0.0)
    assert msg.get_type() == "MISSION_SET_CURRENT" and msg.seq == 2
    sc.on_message(current(0, 5), 0.1)  # the periodic broadcast from before
    assert not sc.done
    assert types(sc.on_tick(0.3)) == ["MISSION_SET_CURRENT"]
    sc.on_message(current(2, 5), 0.4)
    assert sc.result.ok and sc.result.mission_result is None


@pytest.mark.parametrize(("total", "fragment"), [(65535, "no mission"), (2, "has 2 items")])
def test_set_current_fails_fast_when_the_item_does_not_exist(total, fragment):
    sc = MissionSetCurrent(2)
    sc.start(0.0)
    sc.on_message(current(0, total), 0.1)
    assert sc.result.status is TransferStatus.REJECTED and fragment in sc.result.detail


def test_set_current_times_out():
    sc = MissionSetCurrent(1, item_timeout_s=1.0)
    sc.start(0.0)
    sc.on_tick(1.0)
    assert sc.result.status is TransferStatus.TIMEOUT
    with pytest.raises(ValueError):
        MissionSetCurrent(70000)


# ---------------------------------------------------------------- drive


def test_drive_runs_a_transfer_over_a_blocking_link():
    server = MissionServer()
    inbox: list = []
    clock = [0.0]

    def send(msg):
        for reply in server.on_message(from_gcs(msg), clock[0]):
            inbox.append(from_vehicle(reply))

    def receive(timeout_s):
        clock[0] += timeout_s
        return inbox.pop(0) if inbox else None

    result = drive(MissionUpload(ITEMS), send, receive, lambda: clock[0])
    assert result.ok and server.lists[0] == tuple(ITEMS)
    dl = MissionDownload()
    assert drive(dl, send, receive, lambda: clock[0]).ok
    assert [i.lat_deg for i in dl.items] == [i.lat_deg for i in ITEMS]
    assert drive(MissionSetCurrent(2), send, receive, lambda: clock[0]).ok
    assert drive(MissionClear(), send, receive, lambda: clock[0]).ok
    assert server.lists[0] == ()
