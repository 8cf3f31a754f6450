"""Parameter set with echo confirmation, driven with a fake clock."""

import math

from groundnav.link import messages as mav
from groundnav.protocol.params import ParamSet, decode_value, int32_to_wire, wire_to_int32


def echo(name: str, value: float, param_type: int = 9, sysid: int = 1):
    msg = mav.make("PARAM_VALUE", param_id=name, param_value=value, param_type=param_type, param_count=1, param_index=0)
    return mav.Parser().feed(mav.Encoder(sysid, 1).encode(msg))[0]


def test_matching_echo_confirms():
    p = ParamSet("NAV_ACC_RAD", 3.0, False, target_system=1)
    assert [m.get_type() for m in p.start(0.0)] == ["PARAM_SET"]
    p.on_message(echo("OTHER", 3.0), 0.1)
    assert not p.done
    p.on_message(echo("NAV_ACC_RAD", 3.0), 0.2)
    assert p.result.ok and p.result.echoed == 3.0


def test_different_echo_is_a_refusal_naming_the_kept_value():
    p = ParamSet("NAV_ACC_RAD", 500.0, False, target_system=1)
    p.start(0.0)
    p.on_message(echo("NAV_ACC_RAD", 3.0), 0.2)
    p.on_tick(1.0)  # no STATUSTEXT followed: the refusal stands without a reason
    assert not p.result.ok and "kept 3" in p.result.text


def test_set_is_resent_until_the_deadline_then_times_out():
    p = ParamSet("X", 1.0, False, target_system=1, resend_s=0.5, timeout_s=2.0)
    p.start(0.0)
    sent = sum(len(p.on_tick(t / 10)) for t in range(1, 25))
    assert sent == 3 and p.done and not p.result.ok and math.isnan(p.result.echoed)


def test_integers_travel_bytewise():
    assert wire_to_int32(int32_to_wire(4001)) == 4001
    p = ParamSet("SYS_AUTOSTART", 4001, True, target_system=1)
    (msg,) = p.start(0.0)
    assert wire_to_int32(msg.param_value) == 4001 and msg.param_type == 6
    p.on_message(echo("SYS_AUTOSTART", int32_to_wire(4001), param_type=6), 0.1)
    assert p.result.ok
    assert decode_value(echo("SYS_AUTOSTART", int32_to_wire(-7), param_type=6)) == (-7.0, True)


def statustext(text: str, sysid: int = 1):
    msg = mav.make("STATUSTEXT", severity=4, text=text)
    return mav.Parser().feed(mav.Encoder(sysid, 1).encode(msg))[0]


def test_refusal_carries_the_vehicles_reason_from_its_statustext():
    p = ParamSet("NAV_ACC_RAD", -1.0, False, target_system=1)
    p.start(0.0)
    p.on_message(echo("NAV_ACC_RAD", 3.0), 0.1)
    assert not p.done  # waiting for the reason
    p.on_message(statustext("something else"), 0.15)
    p.on_message(statustext("NAV_ACC_RAD: -1.0 outside [0.05, 200.0] m"), 0.2)
    assert p.done and not p.result.ok
    assert p.result.text == "refused: NAV_ACC_RAD: -1.0 outside [0.05, 200.0] m (vehicle kept 3)"


def test_refusal_without_a_reason_is_reported_after_the_wait():
    p = ParamSet("NAV_ACC_RAD", -1.0, False, target_system=1)
    p.start(0.0)
    p.on_message(echo("NAV_ACC_RAD", 3.0), 0.1)
    assert p.on_tick(0.3) == [] and not p.done
    p.on_tick(0.7)
    assert p.done and p.result.text == "refused: vehicle kept 3 (asked -1)"
