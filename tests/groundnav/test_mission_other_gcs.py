"""A transfer notices another ground station's transfer and never answers for it."""

from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import waypoint
from groundnav.protocol.mission import MissionDownload, MissionUpload, TransferStatus

from .mission_harness import from_vehicle

ME, OTHER = (255, 190), (255, 25)


def _upload():
    items = [waypoint(47.0 + i * 1e-4, 8.0, 10.0) for i in range(3)]
    return MissionUpload(items, 1, 1, own_system=ME[0], own_component=ME[1])


def test_a_request_for_another_component_of_our_system_is_not_answered():
    up = _upload()
    up.start(0.0)
    other = from_vehicle(mavlink.MAVLink_mission_request_int_message(*OTHER, 0, 0))
    assert up.on_message(other, 0.1) == []
    mine = from_vehicle(mavlink.MAVLink_mission_request_int_message(*ME, 0, 0))
    (item,) = up.on_message(mine, 0.2)
    assert item.seq == 0


def test_denied_after_seeing_another_transfer_is_reported_as_busy():
    up = _upload()
    up.start(0.0)
    up.on_message(from_vehicle(mavlink.MAVLink_mission_request_int_message(*OTHER, 3, 0)), 0.1)
    up.on_message(from_vehicle(mavlink.MAVLink_mission_ack_message(*ME, mavlink.MAV_MISSION_DENIED, 0)), 0.2)
    assert up.result.status is TransferStatus.BUSY
    assert up.result.mission_result == mavlink.MAV_MISSION_DENIED
    assert str(up.result).startswith("busy: another ground station is transferring a mission")


def test_the_vehicles_busy_text_explains_a_takeover_of_a_download():
    down = MissionDownload(1, 1, own_system=ME[0], own_component=ME[1])
    down.start(0.0)
    text = mavlink.MAVLink_statustext_message(4, b"mission transfer in progress", 0, 0)
    down.on_message(from_vehicle(text), 0.1)
    cancelled = mavlink.MAVLink_mission_ack_message(*ME, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0)
    down.on_message(from_vehicle(cancelled), 0.2)
    assert down.result.status is TransferStatus.BUSY


def test_denied_for_another_reason_stays_a_plain_rejection():
    up = _upload()
    up.start(0.0)
    up.on_message(from_vehicle(mavlink.MAVLink_mission_ack_message(*ME, mavlink.MAV_MISSION_DENIED, 0)), 0.2)
    assert up.result.status is TransferStatus.REJECTED
