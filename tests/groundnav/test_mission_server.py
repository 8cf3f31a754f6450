"""The stand-in vehicle's mission service behaves like PX4's (docs/mavlink-interface.md, "Mission and parameter services")."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import MissionType, waypoint
from groundnav.protocol.mission import encode_item
from groundnav.protocol.mission_server import MissionServer
from tests.groundnav.mission_harness import Endpoint

ITEMS = (waypoint(47.0, 8.0, 10.0), waypoint(47.001, 8.0, 12.0))


def gcs_msg(msg, system=255):
    (decoded,) = Endpoint(1, 1).receive(Endpoint(system, 190).wire(msg))
    return decoded


def count(n, system=255, mission_type=0):
    return gcs_msg(mavlink.MAVLink_mission_count_message(1, 1, n, mission_type), system)


def item(seq, system=255):
    return gcs_msg(encode_item(ITEMS[seq], seq, 1, 1), system)


def test_upload_is_committed_only_after_the_last_item():
    s = MissionServer()
    (req,) = s.on_message(count(2), 0.0)
    assert (req.get_type(), req.seq, req.target_system) == ("MISSION_REQUEST_INT", 0, 255)
    s.on_message(item(0), 0.1)
    assert s.lists[0] == ()
    (done,) = s.on_message(item(1), 0.2)
    assert done.get_type() == "MISSION_ACK" and done.type == 0
    assert s.lists[0] == ITEMS


def test_missing_item_is_rerequested_every_250_ms_and_partner_dropped_after_5_s():
    s = MissionServer()
    s.on_message(count(2), 0.0)
    assert s.on_tick(0.2) == []
    (again,) = s.on_tick(0.25)
    assert again.seq == 0
    s.on_tick(5.0)
    # Idle again: a new partner may upload.
    assert s.on_message(count(1, system=200), 5.1)[0].get_type() == "MISSION_REQUEST_INT"


def test_duplicate_last_item_gets_the_ack_again():
    s = MissionServer()
    s.on_message(count(2), 0.0)
    s.on_message(item(0), 0.1)
    s.on_message(item(1), 0.2)
    (again,) = s.on_message(item(1), 0.3)
    assert again.get_type() == "MISSION_ACK" and again.type == 0


def test_too_many_items_get_no_space_and_zero_clears():
    s = MissionServer(capacity=1)
    (nack,) = s.on_message(count(2), 0.0)
    assert nack.type == mavlink.MAV_MISSION_NO_SPACE
    s.lists[0] = ITEMS
    (ok,) = s.on_message(count(0), 0.1)
    assert ok.type == 0 and s.lists[0] == ()


def test_busy_with_one_partner_answers_another_with_error():
    s = MissionServer()
    s.on_message(count(2), 0.0)
    (nack,) = s.on_message(count(2, system=200), 0.1)
    assert nack.type == mavlink.MAV_MISSION_ERROR and nack.target_system == 200


def test_download_request_beyond_the_list_is_an_error():
    s = MissionServer()
    s.lists[0] = ITEMS
    (cnt,) = s.on_message(gcs_msg(mavlink.MAVLink_mission_request_list_message(1, 1, 0)), 0.0)
    assert cnt.count == 2
    (nack,) = s.on_message(gcs_msg(mavlink.MAVLink_mission_request_int_message(1, 1, 5, 0)), 0.1)
    assert nack.type == mavlink.MAV_MISSION_ERROR


def test_set_current_beyond_the_list_changes_nothing_and_clear_all_empties_every_list():
    s = MissionServer()
    s.lists[0] = ITEMS
    (cur,) = s.on_message(gcs_msg(mavlink.MAVLink_mission_set_current_message(1, 1, 1)), 0.0)
    assert (cur.seq, cur.total) == (1, 2)
    (cur,) = s.on_message(gcs_msg(mavlink.MAVLink_mission_set_current_message(1, 1, 9)), 0.1)
    assert cur.seq == 1
    s.lists[MissionType.FENCE] = ITEMS
    s.on_message(gcs_msg(mavlink.MAVLink_mission_clear_all_message(1, 1, 255)), 0.2)
    assert all(v == () for v in s.lists.values())
    assert s.mission_current().total == 65535
