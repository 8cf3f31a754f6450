"""A companion computer of this vehicle (our system id, component 191) is served; our own frames are not."""

from __future__ import annotations

from tests.mavlink.harness import API, Harness, command_long, of_type
from vehicle_sim.mavlink.wire import Encoder, mav


def _interval_request():
    return command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HIGHRES_IMU, 10_000)


def test_a_companion_on_our_system_id_gets_its_stream_request_answered():
    h = Harness()
    h.client = Encoder(1, 191)
    acks = of_type(h.send(_interval_request(), API), "COMMAND_ACK")
    assert [a.result for a in acks] == [mav.MAV_RESULT_ACCEPTED]
    assert h.endpoint.stats.own_echo == 0


def test_our_own_system_and_component_coming_back_is_still_an_echo():
    h = Harness()
    h.client = Encoder(1, 1)
    assert not of_type(h.send(_interval_request(), API), "COMMAND_ACK")
    assert h.endpoint.stats.own_echo == 1
