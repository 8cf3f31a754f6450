import math

import pytest

from tests.mavlink.harness import API, GCS, Harness, of_type
from vehicle_sim.autopilot.params import PARAMS, ParamType
from vehicle_sim.mavlink.params import int32_to_wire, wire_to_int32
from vehicle_sim.mavlink.wire import mav


def _set(name: str, value: float, ptype: int):
    return mav.MAVLink_param_set_message(1, 1, name.encode(), value, ptype)


def _read(name: str = "", index: int = -1):
    return mav.MAVLink_param_request_read_message(1, 1, name.encode(), index)


def test_request_list_sends_every_parameter_with_its_index_type_and_count():
    h = Harness()
    out = of_type(h.send(mav.MAVLink_param_request_list_message(1, 1)) + h.advance(1.0), "PARAM_VALUE")
    assert len(out) == len(PARAMS)
    assert [m.param_index for m in out] == list(range(len(PARAMS)))
    assert {m.param_count for m in out} == {len(PARAMS)}
    for msg, spec in zip(out, PARAMS):
        assert msg.param_id == spec.name
        assert msg.param_type == int(spec.type)


def test_integers_are_encoded_bytewise_like_px4():
    (msg,) = of_type(Harness().send(_read("SYS_AUTOSTART")), "PARAM_VALUE")
    assert msg.param_type == mav.MAV_PARAM_TYPE_INT32
    assert msg.param_value != 4001.0 and wire_to_int32(msg.param_value) == 4001


def test_float_set_round_trips_and_the_echo_is_broadcast():
    from vehicle_sim.mavlink.wire import Decoder

    h = Harness()
    h.send(_set("MIS_TAKEOFF_ALT", 10.0, mav.MAV_PARAM_TYPE_REAL32))
    echo_links = {
        link for link, data in h.raw if of_type(Decoder().decode_datagram(data), "PARAM_VALUE")
    }
    assert echo_links == {API, GCS}
    assert h.vehicle.params["MIS_TAKEOFF_ALT"] == 10.0
    (msg,) = of_type(h.send(_read("MIS_TAKEOFF_ALT")), "PARAM_VALUE")
    assert msg.param_value == 10.0 and msg.param_type == mav.MAV_PARAM_TYPE_REAL32


def test_int_set_round_trips_bytewise():
    h = Harness()
    out = h.send(_set("SYS_AUTOSTART", int32_to_wire(4010), mav.MAV_PARAM_TYPE_INT32))
    (msg,) = of_type(out, "PARAM_VALUE")
    assert wire_to_int32(msg.param_value) == 4010 and h.vehicle.params["SYS_AUTOSTART"] == 4010


def test_out_of_range_set_is_refused_and_echoes_the_stored_value():
    h = Harness()
    out = h.send(_set("MIS_TAKEOFF_ALT", 1000.0, mav.MAV_PARAM_TYPE_REAL32))
    (msg,) = of_type(out, "PARAM_VALUE")
    assert msg.param_value == 5.0
    assert "outside" in of_type(out, "STATUSTEXT")[0].text
    assert h.vehicle.params["MIS_TAKEOFF_ALT"] == 5.0


@pytest.mark.parametrize(
    "name, value, ptype",
    [
        ("SYS_AUTOSTART", 4010.0, mav.MAV_PARAM_TYPE_REAL32),
        ("MIS_TAKEOFF_ALT", int32_to_wire(10), mav.MAV_PARAM_TYPE_INT32),
        ("MIS_TAKEOFF_ALT", math.nan, mav.MAV_PARAM_TYPE_REAL32),
        ("MIS_TAKEOFF_ALT", 10.0, 42),
    ],
)
def test_wrong_type_or_bad_value_changes_nothing_and_echoes_the_own_type(name, value, ptype):
    h = Harness()
    before = h.vehicle.params[name]
    (msg,) = of_type(h.send(_set(name, value, ptype)), "PARAM_VALUE")
    assert msg.param_type == int(h.vehicle.params.spec(name).type)
    assert h.vehicle.params[name] == before


def test_unknown_name_gets_no_param_value():
    h = Harness()
    assert of_type(h.send(_read("NO_SUCH_PARAM")), "PARAM_VALUE") == []
    assert of_type(h.send(_set("NO_SUCH_PARAM", 1.0, 9)), "PARAM_VALUE") == []


def test_read_by_index_ignores_the_name():
    (msg,) = of_type(Harness().send(_read("ignored", 3)), "PARAM_VALUE")
    assert msg.param_index == 3 and msg.param_id == PARAMS[3].name
    assert PARAMS[3].type in (ParamType.INT32, ParamType.REAL32)
    assert of_type(Harness().send(_read("", 10_000)), "PARAM_VALUE") == []


def _hash(h: Harness) -> int:
    (msg,) = of_type(h.send(_read("_HASH_CHECK")), "PARAM_VALUE")
    assert msg.param_id == "_HASH_CHECK" and msg.param_type == mav.MAV_PARAM_TYPE_UINT32
    return wire_to_int32(msg.param_value) & 0xFFFFFFFF


def test_hash_check_is_the_crc_of_the_table_and_changes_with_any_value():
    import struct
    import zlib

    h = Harness()
    crc = 0
    for p in PARAMS:  # recomputed independently: name bytes, then the value's four wire bytes
        wire = struct.pack("<i", int(p.default)) if p.type == ParamType.INT32 else struct.pack("<f", p.default)
        crc = zlib.crc32(wire, zlib.crc32(p.name.encode(), crc))
    before = _hash(h)
    assert before == crc
    h.send(_set("NAV_ACC_RAD", 4.0, mav.MAV_PARAM_TYPE_REAL32))
    assert _hash(h) != before
    h.send(_set("NAV_ACC_RAD", 3.0, mav.MAV_PARAM_TYPE_REAL32))
    assert _hash(h) == before
