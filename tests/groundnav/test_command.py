"""COMMAND_LONG delivery: ACK matching, retries, IN_PROGRESS, on a fake clock."""

import math

import pytest

from groundnav.link import messages as mav
from groundnav.protocol import command as cmd


def ack(command, result, src_system=1, target_system=255, progress=0):
    enc = mav.Encoder(src_system, 1)
    msg = mav.make("COMMAND_ACK", command=command, result=result, progress=progress, result_param2=0,
                   target_system=target_system, target_component=190)
    return mav.Parser().feed(enc.encode(msg))[0]


def sender(request=None, **kw):
    return cmd.CommandSender(request or cmd.arm(), target_system=1, ack_timeout_s=1.0, retries=3, **kw)


def test_start_sends_command_long_to_the_vehicle():
    (msg,) = sender().start(0.0)
    assert msg.get_type() == "COMMAND_LONG"
    assert (msg.target_system, msg.target_component, msg.command, msg.confirmation) == (1, 1, 400, 0)
    assert msg.param1 == 1.0 and math.isnan(msg.param7)


def test_accepted_ack_completes():
    s = sender()
    s.start(0.0)
    assert s.on_message(ack(400, 0), 0.1) == []
    assert s.done and s.result.ok and s.result.attempts == 1
    assert s.result.describe() == "arm: ACCEPTED"


def test_resends_after_timeout_with_incremented_confirmation():
    s = sender()
    s.start(0.0)
    assert s.on_tick(0.99) == []
    (again,) = s.on_tick(1.0)
    assert again.confirmation == 1
    (third,) = s.on_tick(2.0)
    assert third.confirmation == 2
    s.on_message(ack(400, 0), 2.1)
    assert s.result.ok and s.result.attempts == 3


def test_gives_up_after_retries_with_timeout_result():
    s = sender()
    sent = len(s.start(0.0))
    t = 0.0
    while not s.done:
        t += 0.1
        sent += len(s.on_tick(t))
    assert sent == 4 and s.result.result is None
    assert s.result.result_name == "TIMEOUT" and not s.result.ok
    assert t == pytest.approx(4.0, abs=0.11)
    assert "no COMMAND_ACK after 4 attempt(s)" in s.result.describe()


def test_rejection_is_reported_verbatim():
    s = sender()
    s.start(0.0)
    s.on_message(ack(400, 1), 0.2)
    assert s.done and not s.result.ok and s.result.result_name == "TEMPORARILY_REJECTED"


@pytest.mark.parametrize("wrong", [
    dict(command=176, result=0),
    dict(command=400, result=0, src_system=2),
    dict(command=400, result=0, target_system=42),
])
def test_acks_for_other_commands_vehicles_or_gcs_are_ignored(wrong):
    s = sender()
    s.start(0.0)
    s.on_message(ack(**wrong), 0.1)
    assert not s.done


def test_ack_addressed_to_broadcast_is_accepted():
    s = sender()
    s.start(0.0)
    s.on_message(ack(400, 0, target_system=0), 0.1)
    assert s.result.ok


def test_in_progress_stops_resends_and_waits_for_final_ack():
    lines = []
    s = sender(in_progress_timeout_s=10.0, on_progress=lines.append)
    s.start(0.0)
    s.on_message(ack(400, 5, progress=40), 0.5)
    assert s.on_tick(5.0) == [] and not s.done
    assert "in progress 40%" in lines[-1]
    s.on_message(ack(400, 0), 6.0)
    assert s.result.ok and s.result.attempts == 1 and s.result.progress_pct == 40


def test_in_progress_then_silence_times_out():
    s = sender(in_progress_timeout_s=10.0)
    s.start(0.0)
    s.on_message(ack(400, 5), 0.5)
    assert s.on_tick(10.4) == []
    s.on_tick(10.6)
    assert s.done and s.result.result is None


def test_mode_commands_use_do_set_mode_with_px4_numbers():
    for request, sub in ((cmd.hold(), 3), (cmd.mission_start(), 4), (cmd.rtl(), 5)):
        assert request.command == 176
        assert request.params[:3] == (1.0, 4.0, float(sub))
    assert cmd.set_mode("POSCTL").params[:3] == (1.0, 3.0, 0.0)
    assert cmd.rtl().description == "rtl"


def test_takeoff_land_disarm_params():
    assert all(math.isnan(p) for p in cmd.takeoff().params)
    assert cmd.takeoff(498.0).params[6] == 498.0 and cmd.takeoff(498.0).command == 22
    assert cmd.land().command == 21
    assert cmd.disarm().params[:2] == (0.0, 0.0)
    assert cmd.disarm(force=True).params[1] == 21196.0
    with pytest.raises(ValueError):
        cmd.takeoff(float("nan"))
