"""Signing end to end: `vehicle-sim run --signing-key` and groundnav with and without the key.

Acceptance of issue 21 item 3: with the key on both sides groundnav arms,
uploads and flies; an unsigned pymavlink client on the same port cannot arm;
without a key groundnav refuses to talk to the signing vehicle; `groundnav
signing setup` installs a key that `--state-dir` keeps across a restart.
"""

import json
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as dialect

from tests.groundnav.test_cli_vehicle_sim import REPO, run, simulator

pytestmark = pytest.mark.e2e
PASSPHRASE = "a passphrase MAVProxy would take too"


def _key_file(directory, passphrase=PASSPHRASE):
    path = directory / f"key-{abs(hash(passphrase))}"
    path.write_text(passphrase + "\n")
    path.chmod(0o600)
    return path


@pytest.fixture(scope="module")
def signed_sim(tmp_path_factory):
    key = _key_file(tmp_path_factory.mktemp("signing"))
    with simulator("--signing-key", str(key)) as url:
        yield url, key


def test_an_unsigned_pymavlink_client_on_the_same_port_cannot_arm(capsys, signed_sim):
    url, key = signed_sim
    port = int(url.rsplit(":", 1)[1])
    client = dialect.MAVLink(None, srcSystem=66, srcComponent=1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(3):
            arm = client.command_long_encode(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0)
            sock.sendto(bytes(arm.pack(client)), ("127.0.0.1", port))
            time.sleep(0.2)
    finally:
        sock.close()
    code, out, err = run(capsys, "status", "--json", "--connect", url, "--signing-key", str(key), "--settle", "1")
    assert code == 0, err
    assert json.loads(out)["armed"] is False


def test_with_the_key_groundnav_sees_signed_telemetry_uploads_arms_and_takes_off(capsys, signed_sim):
    url, key = signed_sim
    code, out, err = run(capsys, "status", "--json", "--connect", url, "--signing-key", str(key), "--settle", "2")
    assert code == 0, err
    assert json.loads(out)["signing"] == "signed"
    code, _, err = run(capsys, "mission", "upload", str(REPO / "missions" / "loop.plan"), "--connect", url,
                       "--signing-key", str(key))
    assert code == 0, err
    assert run(capsys, "arm", "--connect", url, "--signing-key", str(key))[0] == 0
    code, err = run(capsys, "takeoff", "--alt", "3", "--connect", url, "--signing-key", str(key))[::2]
    assert code == 0, err
    deadline = time.monotonic() + 15.0  # climbing: polled, not a fixed wait
    while True:
        code, out, err = run(capsys, "status", "--json", "--connect", url, "--signing-key", str(key), "--settle", "1")
        status = json.loads(out)
        if status["alt_rel_m"] > 1.0 or time.monotonic() > deadline:
            break
    assert status["armed"] is True and status["alt_rel_m"] > 1.0
    assert run(capsys, "land", "--connect", url, "--signing-key", str(key))[0] == 0


def test_without_the_key_groundnav_says_why_and_sends_nothing(capsys, signed_sim):
    url, _ = signed_sim
    code, _, err = run(capsys, "arm", "--connect", url, "--wait", "5")
    assert code == 1 and "signs its messages" in err and "--signing-key" in err


def test_signing_setup_installs_a_key_the_state_dir_keeps(capsys, tmp_path):
    key = _key_file(tmp_path, "installed over the link")
    state = tmp_path / "state"
    with simulator("--state-dir", str(state)) as url:
        code, _, err = run(capsys, "signing", "setup", "--key", str(key), "--connect", url)
        assert code == 0, err
        code, out, err = run(capsys, "status", "--json", "--connect", url, "--signing-key", str(key), "--settle", "1")
        assert json.loads(out)["signing"] == "signed"
    assert (state / "signing.key").stat().st_mode & 0o777 == 0o600
    with simulator("--state-dir", str(state)) as url:  # restarted: still signing with that key
        assert run(capsys, "status", "--connect", url, "--wait", "5")[0] == 1
        code, out, err = run(capsys, "status", "--json", "--connect", url, "--signing-key", str(key), "--settle", "1")
        assert code == 0 and json.loads(out)["signing"] == "signed"


def test_with_another_key_the_vehicle_ignores_groundnav_and_groundnav_says_why(capsys, signed_sim, tmp_path):
    url, _ = signed_sim
    wrong = _key_file(tmp_path, "not the vehicle's passphrase")
    code, _, err = run(capsys, "status", "--connect", url, "--signing-key", str(wrong), "--wait", "2")
    assert code == 1 and "signs with another key" in err
