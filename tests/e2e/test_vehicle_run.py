"""`vehicle-sim run` in a subprocess over loopback UDP: boot, readiness, shutdown, and
the MAVSDK mission script flying the paper's loop."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from vehicle_sim.mavlink.wire import Decoder, mav

ROOT = Path(__file__).resolve().parents[2]
VEHICLE_SIM = [sys.executable, "-m", "vehicle_sim"]
pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("e2e")]


class Listener:
    """A UDP socket on an ephemeral port that decodes everything the vehicle pushes to it."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.msgs: list[tuple[float, object]] = []
        self._stop = threading.Event()
        self._decoder = Decoder()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, _ = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            now = time.monotonic()
            self.msgs.extend((now, m) for m in self._decoder.decode_datagram(data))

    def of_type(self, kind: str) -> list:
        return [m for _, m in list(self.msgs) if m.get_type() == kind]

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(api: str, gcs: str, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [*VEHICLE_SIM, "run", "--api", api, "--gcs", gcs, *extra],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip


def _wait_for_line(proc: subprocess.Popen, text: str, timeout_s: float) -> list[str]:
    lines: list[str] = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip())
        if text in line:
            return lines
    raise AssertionError(f"no {text!r} within {timeout_s} s; output: {lines}")


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_run_refuses_a_bad_link_url_with_a_clear_message():
    proc = subprocess.run([*VEHICLE_SIM, "run", "--api", "bogus:127.0.0.1:1"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2
    assert "bogus:127.0.0.1:1" in proc.stderr and "udpout:HOST:PORT" in proc.stderr
    # a serial URL is valid; a device that is not a serial port is named, with exit 2
    proc = subprocess.run([*VEHICLE_SIM, "run", "--api", "serial:/dev/null"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 2 and "cannot open /dev/null" in proc.stderr


def test_mavsdk_mission_script_flies_the_paper_loop_against_vehicle_sim_run():
    api_port = _free_udp_port()
    gcs = Listener()
    proc = _start(f"udpout:127.0.0.1:{api_port}", f"udpout:127.0.0.1:{gcs.port}", "--speed", "8")
    try:
        script = subprocess.run(
            [sys.executable, str(ROOT / "missions" / "fly_mission.py"), str(ROOT / "missions" / "loop.plan"),
             "--connect", f"udpin://127.0.0.1:{api_port}", "--timeout", "200"],
            cwd=ROOT, capture_output=True, text=True, timeout=240,
        )  # fmt: skip
        assert script.returncode == 0, script.stdout[-2000:] + script.stderr[-2000:]
        assert "mission finished" in script.stdout and "landed and disarmed" in script.stdout
        reached = {m.seq for m in gcs.of_type("MISSION_ITEM_REACHED")}
        assert {0, 2, 3, 4, 5} <= reached  # takeoff and the four corners (1 is DO_CHANGE_SPEED)
        time.sleep(1.5)  # the GCS link streams EXTENDED_SYS_STATE at 1 Hz, MAVSDK's at 5 Hz
        assert gcs.of_type("EXTENDED_SYS_STATE")[-1].landed_state == mav.MAV_LANDED_STATE_ON_GROUND
        assert not gcs.of_type("HEARTBEAT")[-1].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        assert any(m.mission_state == 5 for m in gcs.of_type("MISSION_CURRENT"))
        home, last = gcs.of_type("HOME_POSITION")[-1], gcs.of_type("GLOBAL_POSITION_INT")[-1]
        north_m = (last.lat - home.latitude) * 1e-7 * 111_320.0
        east_m = (last.lon - home.longitude) * 1e-7 * 111_320.0 * math.cos(math.radians(32.06))
        assert math.hypot(north_m, east_m) < 3.0  # RTL landed at home
    finally:
        _stop(proc)
        gcs.close()


def test_mavsdk_mission_script_reports_a_refused_upload_without_a_traceback(tmp_path):
    plan = json.loads((ROOT / "missions" / "loop.plan").read_text())
    plan["mission"]["items"][2]["params"][4] = 200.0  # latitude 200
    bad = tmp_path / "lat200.plan"
    bad.write_text(json.dumps(plan))
    api_port = _free_udp_port()
    proc = _start(f"udpout:127.0.0.1:{api_port}", f"udpout:127.0.0.1:{_free_udp_port()}")
    try:
        script = subprocess.run(
            [sys.executable, str(ROOT / "missions" / "fly_mission.py"), str(bad),
             "--connect", f"udpin://127.0.0.1:{api_port}", "--timeout", "60"],
            cwd=ROOT, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        _stop(proc)
    assert script.returncode != 0
    assert "Traceback" not in script.stderr, script.stderr[-2000:]
    assert "fly_mission: upload of lat200.plan refused (INVALID_ARGUMENT)" in script.stderr
    assert "old mission" in script.stderr


def test_run_boots_in_2_s_serves_the_example_scripts_and_stops_on_sigterm():
    api_port = _free_udp_port()
    gcs = Listener()
    t0 = time.monotonic()
    proc = _start(f"udpout:127.0.0.1:{api_port}", f"udpout:127.0.0.1:{gcs.port}", "--speed", "8")
    connect = ["--connect", f"udpin://127.0.0.1:{api_port}"]
    try:
        _wait_for_line(proc, "vehicle-sim: ready", 120.0)
        beats = [(t, m) for t, m in list(gcs.msgs) if m.get_type() == "HEARTBEAT"]
        assert beats and beats[0][0] - t0 < 2.0
        assert beats[0][1].system_status == mav.MAV_STATE_BOOT
        assert beats[0][1].autopilot == mav.MAV_AUTOPILOT_PX4
        telemetry = subprocess.run(
            [sys.executable, str(ROOT / "missions" / "telemetry.py"), *connect, "--count", "3"],
            cwd=ROOT, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert telemetry.returncode == 0, telemetry.stderr[-2000:]
        assert "autopilot PX4" in telemetry.stdout and "gps=FIX_3D" in telemetry.stdout
        assert gcs.of_type("HEARTBEAT")[-1].system_status == mav.MAV_STATE_STANDBY
        assert gcs.of_type("ESTIMATOR_STATUS") and gcs.of_type("NAMED_VALUE_FLOAT")
        flight = subprocess.run(
            [sys.executable, str(ROOT / "missions" / "takeoff_and_land.py"), *connect,
             "--altitude", "4", "--hover", "1"],
            cwd=ROOT, capture_output=True, text=True, timeout=180,
        )  # fmt: skip
        assert flight.returncode == 0, flight.stdout[-2000:] + flight.stderr[-2000:]
        assert "landed and disarmed" in flight.stdout
        rel_alts = [m.relative_alt for m in gcs.of_type("GLOBAL_POSITION_INT")]
        assert 3500 < max(rel_alts) < 4800  # mm: the 4 m takeoff altitude was flown
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=15)
        assert proc.returncode == 0 and "vehicle-sim: stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        gcs.close()
