"""`groundnav` commands against the real simulator (`vehicle-sim run`) over loopback UDP."""

import json
import re
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from groundnav import cli
from groundnav.formats.mission_file import load_mission

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.e2e


@contextmanager
def simulator(*extra: str):
    """Run ``vehicle-sim run`` with ``extra`` options; yields a groundnav URL to its GCS link."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vehicle_sim", "run", "--gcs", "udpin:127.0.0.1:0", "--api", "udpin:127.0.0.1:0",
         *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
    )  # fmt: skip
    try:
        port = None
        deadline = time.monotonic() + 60.0
        for line in proc.stdout:
            match = re.search(r"gcs link \S+ \(local port (\d+)\)", line)
            if match:
                port = int(match.group(1))
            if "vehicle-sim: ready" in line or time.monotonic() > deadline:
                break
        assert port is not None, "vehicle-sim did not report its GCS port"
        yield f"udpout:127.0.0.1:{port}"
    finally:
        stop(proc)


def stop(proc: subprocess.Popen) -> None:
    """Terminate a `vehicle-sim` process (SIGTERM, then SIGKILL after 10 s) and reap it."""
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def sim_url():
    with simulator() as url:
        yield url


def run(capsys, *argv):
    code = cli.main([*argv, "--no-log"])
    out, err = capsys.readouterr()
    return code, out, err


def test_status_json_from_the_simulator(capsys, sim_url):
    code, out, err = run(capsys, "status", "--json", "--connect", sim_url, "--settle", "5")
    assert code == 0, err
    data = json.loads(out)
    assert data["sysid"] == 1 and data["mode"] == "HOLD" and data["armed"] is False
    assert data["landed_state"] == "ON_GROUND"
    assert data["gps"]["fix_type"] >= 3 and data["battery"]["voltage_v"] > 10
    assert data["estimator"]["grade"] in ("green", "amber", "red")
    assert any(name.endswith("_tr") for name in data["estimator"]["ratios"])
    assert "ATTITUDE" in data["estimator"]["flag_names"] and data["sensors"]["health"]["3D_GYRO"] == "ok"
    if data["vibration"]["vibration_mps2"] is not None:  # VIBRATION is slow on the GCS link
        assert data["vibration"]["vibration_mps2"]["z"] >= 0.0 and len(data["vibration"]["clipping"]) == 3


def test_mission_upload_download_clear_against_the_simulator(capsys, sim_url, tmp_path):
    sample = REPO / "missions" / "loop.plan"
    sent = load_mission(sample)
    code, out, err = run(capsys, "mission", "upload", str(sample), "--connect", sim_url)
    assert code == 0, err
    back = tmp_path / "back.plan"
    code, out, err = run(capsys, "mission", "download", str(back), "--connect", sim_url)
    assert code == 0, err
    got = load_mission(back)
    assert [(i.command, i.frame) for i in got.items] == [(i.command, i.frame) for i in sent.items]  # 3 stays 3
    for a, b in zip(sent.items, got.items):
        assert b.params == pytest.approx(a.params, abs=1e-6, nan_ok=True)
    assert (got.meta.cruise_speed_mps, got.meta.hover_speed_mps) == (2.0, 2.0)  # loop.plan's 2/2, not 15/5
    assert got.planned_home is not None
    assert run(capsys, "mission", "clear", "--connect", sim_url)[0] == 0
    code, out, err = run(capsys, "status", "--json", "--connect", sim_url, "--settle", "2")
    assert json.loads(out)["mission"]["state"] == "NO_MISSION"


def test_a_plan_with_fence_and_rally_round_trips_through_the_simulator_field_by_field(capsys, sim_url, tmp_path):
    from tests.groundnav.test_cli_mission import assert_same_fence_and_rally

    sample = REPO / "missions" / "loop-fenced.plan"
    sent = load_mission(sample)
    code, out, err = run(capsys, "mission", "upload", str(sample), "--connect", sim_url)
    assert code == 0, err
    assert re.search(r"^fence: accepted.* 5 items", out, re.M) and re.search(r"^rally: accepted.* 1 item", out, re.M)
    back = tmp_path / "back.plan"
    code, out, err = run(capsys, "mission", "download", str(back), "--connect", sim_url)
    assert code == 0, err
    got = load_mission(back)
    assert [(i.command, i.frame) for i in got.items] == [(i.command, i.frame) for i in sent.items]
    assert_same_fence_and_rally(sent, got)
    assert run(capsys, "mission", "upload", str(REPO / "missions" / "loop.plan"), "--connect", sim_url)[0] == 0
    code, out, err = run(capsys, "mission", "download", str(back), "--connect", sim_url)
    assert code == 0 and load_mission(back).fence is None and load_mission(back).rally is None


def test_status_says_unsigned_without_a_key(capsys, sim_url):
    code, out, err = run(capsys, "status", "--json", "--connect", sim_url, "--settle", "1")
    assert code == 0, err
    assert json.loads(out)["signing"] == "UNSIGNED"
