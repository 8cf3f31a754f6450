from vehicle_sim.mavlink.wire import Decoder, Encoder, mav


def _heartbeat() -> bytes:
    return Encoder(1, 1).pack(mav.MAVLink_heartbeat_message(2, 12, 1, 0, 3, 3))


def test_frames_are_mavlink2_whatever_the_environment_says(monkeypatch):
    monkeypatch.delenv("MAVLINK20", raising=False)
    frame = _heartbeat()
    assert frame[0] == 0xFD and frame[5:7] == bytes([1, 1])


def test_stream_decoder_reassembles_frames_split_across_chunks():
    frame = _heartbeat() * 2
    d = Decoder()
    got = d.decode_stream(frame[:7]) + d.decode_stream(frame[7:20]) + d.decode_stream(frame[20:])
    assert [m.get_type() for m in got] == ["HEARTBEAT", "HEARTBEAT"]


def test_a_truncated_datagram_cannot_swallow_the_next_one():
    d = Decoder()
    frame = _heartbeat()
    assert d.decode_datagram(frame[:9]) == []
    assert [m.get_type() for m in d.decode_datagram(frame)] == ["HEARTBEAT"]


def test_bad_crc_is_counted_and_dropped():
    d = Decoder()
    frame = bytearray(_heartbeat())
    frame[-1] ^= 0xFF
    assert d.decode_datagram(bytes(frame)) == []
    assert d.stats.frames_bad == 1 and d.stats.frames_ok == 0


def test_mavlink1_frames_from_a_peer_are_still_understood():
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=0)
    frame = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(enc, force_mavlink1=True)
    assert frame[0] == 0xFE
    assert [m.get_type() for m in Decoder().decode_datagram(bytes(frame))] == ["HEARTBEAT"]
