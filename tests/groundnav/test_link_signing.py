"""Signing on the ground station: the key file, what is accepted, never sending unsigned to a signer.

The vehicle's frames are signed by pymavlink's own signing with the key MAVProxy
derives from the same passphrase (SHA-256 of its UTF-8 bytes).
"""

import hashlib
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as dialect

from groundnav.config import ConfigError, LinkConfig, config_from_dict
from groundnav.link import messages as mav
from groundnav.link.mavlink_io import LinkError, open_link
from groundnav.link.signing import (
    SIGNED,
    SIGNED_NO_KEY,
    UNSIGNED,
    LinkSigning,
    SigningKeyError,
    load_key,
    passphrase_key,
    signing_state,
)

PASSPHRASE = "ground and air agree"
KEY = hashlib.sha256(PASSPHRASE.encode("utf-8")).digest()
NOW_UNIX_S = 1_766_000_000.0


def _ticks(unix_s: float) -> int:
    return int((unix_s - 1_420_070_400) * 100_000)


def _vehicle(key: bytes | None, stamp_s: float = NOW_UNIX_S, sysid: int = 1) -> dialect.MAVLink:
    sender = dialect.MAVLink(None, srcSystem=sysid, srcComponent=1)
    if key is not None:
        sender.signing.secret_key = key
        sender.signing.sign_outgoing = True
        sender.signing.timestamp = _ticks(stamp_s)
    return sender


def _heartbeat():
    return mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3, mavlink_version=3)


def _statustext():
    return mav.make("STATUSTEXT", severity=4, text="spoofed")


def _received(sender: dialect.MAVLink, msg):
    (parsed,) = mav.Parser().feed(bytes(msg.pack(sender)))
    return parsed


def _key_file(tmp_path, text=PASSPHRASE + "\n", mode=0o600):
    path = tmp_path / "key"
    path.write_text(text, encoding="utf-8")
    path.chmod(mode)
    return path


def test_the_key_is_mavproxys_sha256_of_the_first_line(tmp_path):
    assert passphrase_key(PASSPHRASE) == KEY
    assert load_key(_key_file(tmp_path, PASSPHRASE + "\r\nignored\n")) == KEY


@pytest.mark.parametrize("mode", [0o640, 0o604])
def test_a_key_file_others_can_read_is_refused(tmp_path, mode):
    with pytest.raises(SigningKeyError, match="let others read it; chmod 600"):
        load_key(_key_file(tmp_path, mode=mode))


def test_with_a_key_only_our_signatures_get_in_and_are_marked():
    signing = LinkSigning(KEY, lambda: NOW_UNIX_S)
    good = _received(_vehicle(KEY), _heartbeat())
    assert signing.accept(good) and good.get_signed() and signing_state(good) == SIGNED
    forged = _received(_vehicle(passphrase_key("guess")), _statustext())
    assert not signing.accept(forged) and signing.rejected == 1


def test_a_replayed_or_far_future_frame_is_dropped_and_a_forgery_cannot_stall_the_stream():
    signing = LinkSigning(KEY, lambda: NOW_UNIX_S)
    vehicle = _vehicle(KEY)
    frame = bytes(_heartbeat().pack(vehicle))
    assert signing.accept(mav.Parser().feed(frame)[0])
    assert not signing.accept(mav.Parser().feed(frame)[0])  # the same frame again
    assert not signing.accept(_received(_vehicle(KEY, NOW_UNIX_S + 61), _heartbeat()))
    signing.accept(_received(_vehicle(passphrase_key("guess"), NOW_UNIX_S + 50), _heartbeat()))
    assert signing.accept(_received(vehicle, _heartbeat()))  # the real stream goes on


def test_once_a_vehicle_signs_its_unsigned_frames_are_dropped_except_heartbeats():
    signing = LinkSigning(KEY, lambda: NOW_UNIX_S)
    assert signing.accept(_received(_vehicle(None), _statustext()))  # a vehicle without a key yet
    signing.accept(_received(_vehicle(KEY), _heartbeat()))
    assert not signing.accept(_received(_vehicle(None), _statustext()))
    unsigned_hb = _received(_vehicle(None), _heartbeat())
    assert signing.accept(unsigned_hb) and signing_state(unsigned_hb) == UNSIGNED


def test_without_a_key_a_signing_vehicle_forbids_sending():
    signing = LinkSigning(None, lambda: NOW_UNIX_S)
    assert signing.may_send
    hb = _received(_vehicle(KEY), _heartbeat())
    assert signing.accept(hb) and signing_state(hb) == SIGNED_NO_KEY
    assert not signing.may_send


def test_the_config_file_names_the_key_and_signing_needs_mavlink2():
    config = config_from_dict({"link": {"signing_key": "~/.groundnav.key"}})
    assert config.link.signing_key == "~/.groundnav.key"
    with pytest.raises(ConfigError, match="signing_key needs mavlink2"):
        config_from_dict({"link": {"signing_key": "k", "mavlink2": False}})


def _udp_vehicle():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.3)
    return sock


def _frames(sock, duration_s):
    out = []
    deadline = time.monotonic() + duration_s
    while time.monotonic() < deadline:
        try:
            out.append(sock.recv(65535))
        except TimeoutError:
            pass
    return out


def test_a_link_with_a_key_signs_everything_it_sends(tmp_path):
    vehicle = _udp_vehicle()
    config = LinkConfig(url=f"udpout:127.0.0.1:{vehicle.getsockname()[1]}", heartbeat_period_s=0.1,
                        signing_key=str(_key_file(tmp_path)))
    try:
        with open_link(config) as link:
            link.send(mav.make("COMMAND_LONG", target_system=1, target_component=1, command=400, confirmation=0,
                               param1=1, param2=0, param3=0, param4=0, param5=0, param6=0, param7=0))
            frames = _frames(vehicle, 0.5)
    finally:
        vehicle.close()
    checker = dialect.MAVLink(None)
    checker.signing.secret_key = KEY
    checker.robust_parsing = True
    msgs = [m for f in frames for m in (checker.parse_buffer(f) or [])]
    assert {m.get_type() for m in msgs} >= {"HEARTBEAT", "COMMAND_LONG"}
    assert checker.signing.goodsig_count == len(frames) and checker.signing.badsig_count == 0


def test_without_a_key_nothing_is_sent_to_a_vehicle_that_signs():
    vehicle = _udp_vehicle()
    sender = _vehicle(KEY)
    with open_link(LinkConfig(url=f"udpout:127.0.0.1:{vehicle.getsockname()[1]}", heartbeat_period_s=0.1)) as link:
        assert _frames(vehicle, 0.3)  # our heartbeats go out while nobody signs
        vehicle.sendto(bytes(_heartbeat().pack(sender)), link.local_address)
        assert link.wait_vehicle(2.0) == 1
        time.sleep(0.2)
        _frames(vehicle, 0.2)  # drain what crossed
        link.send(_statustext())
        assert _frames(vehicle, 0.5) == [] and link.unsigned_refused > 0
    vehicle.close()


def test_a_key_file_problem_is_a_link_error(tmp_path):
    with pytest.raises(LinkError, match="chmod 600"):
        open_link(LinkConfig(url="udpin:127.0.0.1:0", signing_key=str(_key_file(tmp_path, mode=0o644))))


def test_every_link_command_takes_the_key_and_refuses_a_readable_one(tmp_path, capsys):
    from groundnav import cli

    bad = str(_key_file(tmp_path, mode=0o644))
    for argv in (["status"], ["arm"], ["mission", "clear"], ["signing", "setup", "--key", bad], ["demo"]):
        code = cli.main([*argv, "--signing-key", bad, "--no-log", *(["--port", "0"] if argv == ["demo"] else [])])
        assert code == 1 and "chmod 600" in capsys.readouterr().err, argv


def test_a_fifo_named_as_the_key_is_refused_without_hanging(tmp_path):
    import os

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    with pytest.raises(SigningKeyError, match="not a regular file"):
        load_key(fifo)
