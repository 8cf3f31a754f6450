from tests.mavlink.harness import CLIENT_COMP, CLIENT_SYS, Harness
from vehicle_sim.mavlink.wire import mav


def test_timesync_request_is_answered_with_our_boot_clock():
    h = Harness()
    h.advance(2.0)
    out = h.send(mav.MAVLink_timesync_message(0, 123456789))
    assert len(out) == 1 and out[0].get_type() == "TIMESYNC"
    assert out[0].ts1 == 123456789
    assert abs(out[0].tc1 - 2.0e9) < 0.05e9


def test_timesync_response_is_not_answered():
    assert Harness().send(mav.MAVLink_timesync_message(5, 7)) == []


def test_ping_is_echoed_to_the_sender():
    out = Harness().send(mav.MAVLink_ping_message(42_000, 7, 0, 0))
    assert len(out) == 1
    pong = out[0]
    assert (pong.time_usec, pong.seq) == (42_000, 7)
    assert (pong.target_system, pong.target_component) == (CLIENT_SYS, CLIENT_COMP)


def test_ping_reply_addressed_to_someone_is_ignored():
    assert Harness().send(mav.MAVLink_ping_message(1, 1, 1, 1)) == []
