"""The message factory, encoder and never-raising parser."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundnav.link import messages as mav


def _heartbeat():
    return mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3,
                    mavlink_version=3)


def test_encoded_frames_parse_back_with_ids_and_sequence():
    enc = mav.Encoder(7, 1)
    data = enc.encode(_heartbeat()) + enc.encode(mav.make("STATUSTEXT", severity=4, text="Low battery"))
    out = mav.Parser().feed(data)
    assert [m.get_type() for m in out] == ["HEARTBEAT", "STATUSTEXT"]
    assert [m.get_seq() for m in out] == [0, 1]
    assert out[0].get_srcSystem() == 7 and out[0].get_srcComponent() == 1
    assert out[1].text == "Low battery"


def test_frames_are_mavlink2_without_environment_variable(monkeypatch):
    monkeypatch.delenv("MAVLINK20", raising=False)
    frame = mav.Encoder(1, 1).encode(_heartbeat())
    assert frame[0] == 0xFD


def test_mavlink1_frames_on_request_and_still_parsed():
    frame = mav.Encoder(1, 1, mavlink2=False).encode(_heartbeat())
    assert frame[0] == 0xFE
    assert mav.Parser().feed(frame)[0].get_type() == "HEARTBEAT"


def test_corrupt_crc_and_garbage_are_dropped_and_counted():
    enc = mav.Encoder(1, 1)
    bad = bytearray(enc.encode(_heartbeat()))
    bad[-1] ^= 0xFF
    parser = mav.Parser()
    out = parser.feed(b"\x01\x02junk" + bytes(bad) + enc.encode(_heartbeat()))
    assert [m.get_type() for m in out] == ["HEARTBEAT"]
    assert parser.bad_frames == 2


def test_frame_split_across_feeds_is_reassembled():
    frame = mav.Encoder(1, 1).encode(_heartbeat())
    parser = mav.Parser()
    assert parser.feed(frame[:5]) == []
    assert [m.get_type() for m in parser.feed(frame[5:])] == ["HEARTBEAT"]


def test_unknown_message_id_is_counted_not_returned():
    frame = bytearray(mav.Encoder(1, 1).encode(_heartbeat()))
    frame[7] = 0xEE  # message id low byte -> an id the dialect lacks
    frame[8] = 0xEE
    parser = mav.Parser()
    assert parser.feed(bytes(frame)) == []
    assert parser.unknown_frames + parser.bad_frames == 1


def test_make_names_unknown_fields_and_messages():
    with pytest.raises(ValueError, match="no field.*bogus"):
        mav.make("HEARTBEAT", bogus=1)
    with pytest.raises(ValueError, match="unknown MAVLink message"):
        mav.make("NOT_A_MESSAGE")
    with pytest.raises(ValueError, match="MISSION_COUNT"):
        mav.make("MISSION_COUNT", target_system=1)


def test_make_accepts_a_field_called_name():
    msg = mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_tr", value=1.5)
    out = mav.Parser().feed(mav.Encoder(1, 1).encode(msg))
    assert out[0].name == "gps_p_tr" and out[0].value == 1.5


def test_constants_and_enum_names():
    assert mav.const("MAV_RESULT_ACCEPTED") == 0
    assert mav.enum_name("MAV_RESULT", 2) == "MAV_RESULT_DENIED"
    assert mav.enum_name("MAV_RESULT", 99) == "MAV_RESULT_99"
    with pytest.raises(ValueError):
        mav.const("NOT_A_CONSTANT")


def test_partial_frame_at_end_of_datagram_does_not_swallow_the_next():
    frame = mav.Encoder(1, 1).encode(_heartbeat())
    parser = mav.Parser()
    assert parser.feed(b"\xfd\xff\x00trunc") == []
    parser.end_datagram()
    assert [m.get_type() for m in parser.feed(frame)] == ["HEARTBEAT"]
    assert parser.bad_frames == 1


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400))
def test_parser_never_raises_on_hostile_bytes_and_recovers_at_datagram_end(junk):
    parser = mav.Parser()
    parser.feed(junk)
    parser.end_datagram()
    out = parser.feed(mav.Encoder(1, 1).encode(_heartbeat()))
    assert [m.get_type() for m in out] == ["HEARTBEAT"]
