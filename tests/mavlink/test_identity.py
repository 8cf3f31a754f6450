from tests.mavlink.harness import Harness, command_long, of_type
from vehicle_sim.mavlink.identity import flight_sw_version
from vehicle_sim.mavlink.wire import mav


def test_request_message_148_gets_ack_then_autopilot_version_with_mission_int():
    h = Harness()
    out = h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148.0))
    assert [m.get_type() for m in out] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    ack, version = out
    assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.command == mav.MAV_CMD_REQUEST_MESSAGE
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    assert version.flight_sw_version & 0xFF == 255


def test_legacy_capabilities_request_is_answered_too():
    out = Harness().send(command_long(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1.0))
    assert of_type(out, "AUTOPILOT_VERSION")


def test_flight_sw_version_packs_major_minor_patch_type():
    assert flight_sw_version("1.15.2") == (1 << 24) | (15 << 16) | (2 << 8) | 255


def test_qgc_connect_requests_are_answered_at_once():
    h = Harness()
    out = h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 397.0))  # component metadata: served
    assert of_type(out, "COMMAND_ACK")[0].result == mav.MAV_RESULT_ACCEPTED and of_type(out, "COMPONENT_METADATA")
    for msg_id in (395, 435):  # component information, available modes
        (ack,) = of_type(h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, float(msg_id))), "COMMAND_ACK")
        assert ack.result == mav.MAV_RESULT_DENIED
    params = of_type(h.send(mav.MAVLink_param_request_list_message(1, 1)), "PARAM_VALUE")
    assert params and params[0].param_index == 0  # the list starts at once, then streams
    params += of_type(h.advance(1.0), "PARAM_VALUE")
    assert params[0].param_count == len(params)
    (count,) = of_type(h.send(mav.MAVLink_mission_request_list_message(1, 1, 0)), "MISSION_COUNT")
    assert count.count == 0
