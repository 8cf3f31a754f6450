"""MAVLink 2 signing on the vehicle: what gets in with a key, the key's life, the key file.

The signed client is pymavlink's own signing (``MAVLink.signing``), not our
encoder, with the key derived from a passphrase as MAVProxy derives it.
"""

import hashlib
import os
import stat

import pytest

from tests.mavlink.harness import API, GCS, Harness, command_long, of_type
from vehicle_sim.autopilot.params import ParamType
from vehicle_sim.mavlink.signing import (
    Drop,
    KeyFileError,
    SigningPolicy,
    key_from_passphrase,
    load_state_key,
    read_key_file,
    save_state_key,
    ticks,
)
from vehicle_sim.mavlink.wire import Decoder, mav

PASSPHRASE = "correct horse battery staple"
KEY = hashlib.sha256(PASSPHRASE.encode("utf-8")).digest()
UNIX_S = 1_766_000_000.0  # a fixed wall clock, late 2025


class Clock:
    def __init__(self) -> None:
        self.unix_s = UNIX_S

    def __call__(self) -> float:
        return self.unix_s


def _client(key: bytes | None, stamp_s: float = UNIX_S, link_id: int = 0) -> mav.MAVLink:
    """A pymavlink sender (245/190), signing with ``key`` from ``stamp_s`` when given."""
    client = mav.MAVLink(None, srcSystem=245, srcComponent=190)
    if key is not None:
        client.signing.secret_key = key
        client.signing.sign_outgoing = True
        client.signing.link_id = link_id
        client.signing.timestamp = ticks(stamp_s)
    return client


def _signed_harness(store=None, trusted=(True, True)) -> tuple[Harness, Clock]:
    clock = Clock()
    return Harness(signing=SigningPolicy(KEY, clock, store), trusted=trusted), clock


def _deliver(h: Harness, client: mav.MAVLink, msg, link: int = API) -> list:
    return h.send_bytes(bytes(msg.pack(client)), link)


ARM = command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)


def test_the_key_is_sha256_of_the_passphrase_as_mavproxy_derives_it(tmp_path):
    assert key_from_passphrase(PASSPHRASE) == KEY
    path = tmp_path / "key"
    path.write_bytes(PASSPHRASE.encode() + b"\r\nsecond line ignored\n")
    path.chmod(0o600)
    assert read_key_file(path) == KEY


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644])
def test_a_key_file_readable_by_others_is_refused_like_ssh(tmp_path, mode):
    path = tmp_path / "key"
    path.write_text(PASSPHRASE + "\n")
    path.chmod(mode)
    with pytest.raises(KeyFileError, match="too open.*chmod 600"):
        read_key_file(path)


def test_an_empty_or_missing_key_file_is_a_clear_error(tmp_path):
    path = tmp_path / "key"
    path.write_text("\n")
    path.chmod(0o600)
    with pytest.raises(KeyFileError, match="empty"):
        read_key_file(path)
    with pytest.raises(KeyFileError, match="No such file"):
        read_key_file(tmp_path / "absent")


def test_a_signed_client_with_the_key_arms_and_sees_signed_replies():
    h, _ = _signed_harness()
    out = _deliver(h, _client(KEY), ARM)
    assert h.vehicle.armed and of_type(out, "COMMAND_ACK")[0].result == mav.MAV_RESULT_ACCEPTED
    assert h.raw and all(frame[2] & mav.MAVLINK_IFLAG_SIGNED for _, frame in h.raw)
    checker = mav.MAVLink(None)  # pymavlink verifies our signatures itself
    checker.signing.secret_key = KEY
    checker.robust_parsing = True
    msgs = checker.parse_buffer(b"".join(frame for _, frame in h.raw)) or []
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK"] and checker.signing.goodsig_count == 1


def test_an_unsigned_client_cannot_arm():
    h, _ = _signed_harness()
    out = _deliver(h, _client(None), ARM)
    assert not of_type(out, "COMMAND_ACK") and not h.vehicle.armed and h.endpoint.signing.dropped[Drop.UNSIGNED] == 1


def test_an_unsigned_client_cannot_change_mode():
    h, _ = _signed_harness()
    before = h.vehicle.mode
    _deliver(h, _client(None), command_long(mav.MAV_CMD_DO_SET_MODE, 1, 4, 5))  # AUTO.RTL
    _deliver(h, _client(None), mav.MAVLink_set_mode_message(1, 1, (4 << 16) | (5 << 24)))
    assert h.vehicle.mode == before and h.endpoint.signing.dropped[Drop.UNSIGNED] == 2


def test_an_unsigned_client_cannot_upload_a_mission():
    h, _ = _signed_harness()
    out = _deliver(h, _client(None), mav.MAVLink_mission_count_message(1, 1, 3, 0))
    out += h.advance(1.0)
    assert not of_type(out, "MISSION_REQUEST_INT") and h.endpoint.signing.dropped[Drop.UNSIGNED] == 1


def test_an_unsigned_client_cannot_set_a_parameter():
    h, _ = _signed_harness()
    before = h.vehicle.params["NAV_DLL_ACT"]
    assert before != 0
    off = mav.MAVLink_param_set_message(1, 1, b"NAV_DLL_ACT", 0.0, ParamType.INT32)
    _deliver(h, _client(None), off)
    assert h.vehicle.params["NAV_DLL_ACT"] == before
    _deliver(h, _client(KEY), off)  # the same request, signed, is obeyed
    assert h.vehicle.params["NAV_DLL_ACT"] == 0


def test_a_frame_signed_with_another_key_is_dropped():
    h, _ = _signed_harness()
    _deliver(h, _client(key_from_passphrase("guess")), ARM)
    assert not h.vehicle.armed and h.endpoint.signing.dropped[Drop.BAD_SIGNATURE] == 1


def test_a_captured_signed_frame_sent_again_is_ignored_from_any_link():
    h, _ = _signed_harness()
    client = _client(KEY)
    arm = bytes(ARM.pack(client))
    disarm = bytes(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).pack(client))
    h.send_bytes(arm, API)
    h.send_bytes(disarm, API)
    assert not h.vehicle.armed
    h.send_bytes(arm, API)
    h.send_bytes(arm, GCS)  # another link, another address: the same stream
    assert not h.vehicle.armed and h.endpoint.signing.dropped[Drop.REPLAY] == 2


def test_timestamps_more_than_a_minute_ahead_or_an_old_new_stream_are_dropped():
    h, _ = _signed_harness()
    _deliver(h, _client(KEY, UNIX_S + 61.0), ARM)
    assert h.endpoint.signing.dropped[Drop.AHEAD] == 1
    _deliver(h, _client(KEY, UNIX_S - 120.0, link_id=7), ARM)  # a recording from two minutes ago
    assert h.endpoint.signing.dropped[Drop.REPLAY] == 1 and not h.vehicle.armed
    _deliver(h, _client(KEY, UNIX_S + 30.0), ARM)  # clock skew within the minute is fine
    assert h.vehicle.armed


def test_a_forged_frame_does_not_block_the_real_senders_stream():
    h, _ = _signed_harness()
    _deliver(h, _client(key_from_passphrase("guess"), UNIX_S + 50.0), ARM)  # pymavlink would record 50 s
    _deliver(h, _client(KEY, UNIX_S + 1.0), ARM)
    assert h.vehicle.armed


def test_unsigned_heartbeats_get_in_but_never_hold_off_the_link_loss_failsafe():
    h, _ = _signed_harness()
    hb = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    assert h.endpoint.receive(API, bytes(hb.pack(_client(None))), h.now_s)
    assert h.endpoint.gcs_silence_s(h.now_s) is None
    h.endpoint.receive(API, bytes(hb.pack(_client(KEY))), h.now_s)
    assert h.endpoint.gcs_silence_s(h.now_s) == 0.0


def test_drops_are_reported_once_per_reason_and_counted():
    h, _ = _signed_harness()
    first = of_type(_deliver(h, _client(None), ARM, GCS), "STATUSTEXT")
    assert "unsigned COMMAND_LONG from 245/190" in "".join(m.text for m in first)
    for _ in range(4):
        assert not of_type(_deliver(h, _client(None), ARM, GCS), "STATUSTEXT")
    assert h.endpoint.stats.signing_dropped == 5


def _setup_signing(new_key: bytes) -> mav.MAVLink_message:
    return mav.MAVLink_setup_signing_message(1, 1, list(new_key), ticks(UNIX_S))


def test_setup_signing_unsigned_installs_the_first_key_only_on_a_trusted_link():
    clock = Clock()
    h = Harness(signing=SigningPolicy(None, clock), trusted=(False, True))
    out = _deliver(h, _client(None), _setup_signing(KEY), API)
    assert h.endpoint.signing.key is None and "trusted" in of_type(out, "STATUSTEXT")[0].text
    _deliver(h, _client(None), _setup_signing(KEY), GCS)
    assert h.endpoint.signing.key == KEY
    _deliver(h, _client(None), ARM, GCS)
    assert not h.vehicle.armed  # signing from now on
    _deliver(h, _client(KEY, UNIX_S + 1), ARM, GCS)
    assert h.vehicle.armed


def test_with_a_key_setup_signing_must_be_signed_with_it_and_the_new_key_is_stored():
    stored = []
    h, _ = _signed_harness(store=stored.append)
    new = key_from_passphrase("rotated")
    _deliver(h, _client(None), _setup_signing(new))
    _deliver(h, _client(key_from_passphrase("guess")), _setup_signing(new))
    assert h.endpoint.signing.key == KEY and stored == []
    _deliver(h, _client(KEY), _setup_signing(new))
    assert h.endpoint.signing.key == new and stored == [new]
    h.collect(None)
    h.advance(1.2, link=None)  # heartbeats now carry the new key
    checker = mav.MAVLink(None)
    checker.signing.secret_key = new
    checker.robust_parsing = True
    checker.parse_buffer(h.raw[-1][1])
    assert checker.signing.goodsig_count == 1


def test_the_kept_key_is_private_and_round_trips(tmp_path):
    save_state_key(tmp_path, KEY)
    path = tmp_path / "signing.key"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and load_state_key(tmp_path) == KEY
    os.chmod(path, 0o644)
    with pytest.raises(KeyFileError, match="readable by others"):
        load_state_key(tmp_path)
    save_state_key(tmp_path, None)
    assert load_state_key(tmp_path) is None


def test_without_a_key_unsigned_and_signed_frames_both_get_in():
    h = Harness()
    _deliver(h, _client(None), command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196))
    assert h.vehicle.armed
    disarm = command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
    out = _deliver(h, _client(key_from_passphrase("whatever")), disarm)
    assert not h.vehicle.armed and not any(f[2] & mav.MAVLINK_IFLAG_SIGNED for _, f in h.raw)
    assert Decoder().decode_datagram(h.raw[-1][1]) and of_type(out, "COMMAND_ACK")


def test_a_fifo_or_device_named_as_the_key_is_refused_without_hanging(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    for path in (fifo, tmp_path):
        with pytest.raises(KeyFileError, match="not a regular file|Is a directory"):
            read_key_file(path)
