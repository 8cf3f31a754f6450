"""The companion computer end to end, as a user runs it: the vehicle flies on the companion's estimate.

``vehicle-sim run --companion udpin:127.0.0.1:P --nav external`` (the vehicle listens on its companion
port, as PX4 does), ``vehicle-sim companion --connect udpout:127.0.0.1:P --gcs udpout:127.0.0.1:G``,
and a ground station on G that hears the vehicle through the companion, uploads a short mission with
groundnav's `MissionUpload` through it and starts it, recording a .tlog as a ground station does.
The companion is stopped (SIGTERM) after the first waypoint: the vehicle must fall back to its own
estimate within 0.5 s (said in STATUSTEXT, heard on the vehicle's own GCS link) and fly on. The
tlog, replayed, must give the same estimate every time and the live one. The full loop is measured
by hand (README, "Companion computer").

Run as ``python -m tests.e2e.test_companion_nav [--plan missions/loop.plan] [--nav internal]`` it flies
that plan without killing the companion and prints the figures the README quotes.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from groundnav.model.mission import MavCmd, MavFrame, MissionItem, waypoint
from groundnav.protocol.mission import MissionUpload
from tests.e2e.test_vehicle_run import _free_udp_port
from vehicle_sim.mavlink.wire import Decoder, Encoder, mav
from vehicle_sim.warmup import warm_kernel_cache

ROOT = Path(__file__).resolve().parents[2]
VEHICLE_SIM = [sys.executable, "-m", "vehicle_sim"]
pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("e2e")]
HOME_LAT, HOME_LON = 32.06, 118.79
NORTH_15_M = 15.0 / 111_320.0


def short_mission() -> tuple[MissionItem, ...]:
    """Take off to 5 m, 5 m/s, 15 m north and back: the CI mission (about 20 s of flight)."""
    return (
        MissionItem(command=MavCmd.NAV_TAKEOFF, frame=MavFrame.GLOBAL_RELATIVE_ALT, lat_deg=HOME_LAT,
                    lon_deg=HOME_LON, alt_m=5.0),
        MissionItem(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1.0, param2=5.0),
        waypoint(HOME_LAT + NORTH_15_M, HOME_LON, 5.0, acceptance_radius_m=2.0),
        waypoint(HOME_LAT, HOME_LON, 5.0, acceptance_radius_m=2.0),
    )  # fmt: skip


class Station:
    """A ground station on one UDP port: records every message with its arrival time, answers its sender."""

    def __init__(self, tlog: Path | None = None) -> None:
        self.tlog = open(tlog, "wb") if tlog else None  # noqa: SIM115 (closed in close)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.peer: tuple[str, int] | None = None
        self.msgs: list[tuple[float, object]] = []
        self.encoder = Encoder(255, 190)
        self._decoder = Decoder()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            now = time.monotonic()
            self.peer = addr
            msgs = self._decoder.decode_datagram(data)
            if self.tlog is not None:  # as a ground station records its session: unix us, then the frame
                stamp = struct.pack(">Q", int(time.time() * 1e6))
                self.tlog.write(b"".join(stamp + m.get_msgbuf() for m in msgs))
            with self._lock:
                self.msgs.extend((now, m) for m in msgs)

    def send(self, msg) -> None:
        if self.peer is not None:
            self.sock.sendto(self.encoder.pack(msg), self.peer)

    def since(self, index: int) -> list[tuple[float, object]]:
        with self._lock:
            return self.msgs[index:]

    def of(self, kind: str, component: int | None = None) -> list[tuple[float, object]]:
        return [(t, m) for t, m in self.since(0)
                if m.get_type() == kind and (component is None or m.get_srcComponent() == component)]

    def texts(self) -> list[tuple[float, str]]:
        """Each STATUSTEXT, its chunks (same ``id``) joined, at the time of its first chunk."""
        out: list[tuple[float, str]] = []
        last_id = 0
        for t, m in self.of("STATUSTEXT"):
            if m.id and m.id == last_id and m.chunk_seq:
                out[-1] = (out[-1][0], out[-1][1] + m.text)
            else:
                out.append((t, m.text))
            last_id = m.id
        return out

    def wait_for(self, predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.05)
        raise AssertionError(f"no {what} within {timeout_s} s; last texts: {self.texts()[-8:]}")

    def upload(self, items, timeout_s: float = 20.0) -> None:
        upload = MissionUpload(list(items), target_system=1, target_component=1)
        for m in upload.start(time.monotonic()):
            self.send(m)
        seen = len(self.since(0))
        deadline = time.monotonic() + timeout_s
        while not upload.done and time.monotonic() < deadline:
            time.sleep(0.01)
            new = self.since(seen)
            seen += len(new)
            now = time.monotonic()
            for _, m in new:
                for out in upload.on_message(m, now):
                    self.send(out)
            for out in upload.on_tick(now):
                self.send(out)
        assert upload.result is not None and upload.result.ok, upload.result

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mav.MAVLink_command_long_message(1, 1, command, 0, *p))

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()
        if self.tlog is not None:
            self.tlog.close()


def _spawn(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([*VEHICLE_SIM, *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip


def _end(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        out, _ = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


@dataclass
class Flight:
    """What the ground stations heard: through the companion (`via`) and on the vehicle's own link (`own`)."""

    via: Station
    own: Station
    t_killed: float | None = None
    outputs: list[str] = field(default_factory=list)
    phases: dict[str, float] = field(default_factory=dict)  # wall s from the start to each milestone
    folder: Path | None = None

    def odometry_rate_hz(self, t0: float, t1: float) -> float:
        n = sum(1 for t, _ in self.via.of("ODOMETRY", 191) if t0 <= t <= t1)
        return n / (t1 - t0)

    def agreement(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """(horizontal m, attitude deg) between each ODOMETRY and the vehicle's LOCAL_POSITION_NED /
        ATTITUDE_QUATERNION interpolated to its arrival (all arrive through the companion's forwarding)."""
        pos = self.via.of("LOCAL_POSITION_NED", 1)
        att = self.via.of("ATTITUDE_QUATERNION", 1)
        t_pos, xy = np.array([t for t, _ in pos]), np.array([(m.x, m.y) for _, m in pos])
        t_att, q = np.array([t for t, _ in att]), np.array([(m.q1, m.q2, m.q3, m.q4) for _, m in att])
        odo = [(t, m) for t, m in self.via.of("ODOMETRY", 191) if t0 <= t <= t1 and t_pos[0] <= t <= t_pos[-1]
               and t_att[0] <= t <= t_att[-1]]  # fmt: skip
        t = np.array([t for t, _ in odo])
        p = np.stack([np.interp(t, t_pos, xy[:, i]) for i in range(2)], axis=1)
        qv = np.stack([np.interp(t, t_att, q[:, i]) for i in range(4)], axis=1)  # near neighbours: lerp is fine
        qv /= np.linalg.norm(qv, axis=1, keepdims=True)
        horiz = np.hypot(*(np.array([(m.x, m.y) for _, m in odo]) - p).T)
        dots = np.abs(np.sum(np.array([m.q for _, m in odo]) * qv, axis=1))
        return horiz, np.degrees(2 * np.arccos(np.minimum(dots, 1.0)))


def fly(items, nav: str = "external", kill_after_seq: int | None = None, speed: float = 1.0,
        timeout_s: float = 90.0, record: Path | None = None) -> Flight:  # fmt: skip
    """Fly `items` with the vehicle, the companion and two ground stations; stop the companion after
    MISSION_ITEM_REACHED `kill_after_seq` (None: never). Returns when the last item is reached.
    With `record` (a folder), the ground station on the companion writes ``flight.tlog`` there and the
    companion its estimate, ``live.csv``."""
    reason = warm_kernel_cache()  # on a fresh install both programs would compile every kernel at once
    assert reason is None, reason
    port = _free_udp_port()
    via, own = Station(record / "flight.tlog" if record else None), Station()
    log = ("--log", str(record / "live.csv")) if record else ()
    vehicle = _spawn("run", "--api", f"udpout:127.0.0.1:{_free_udp_port()}", "--gcs", f"udpout:127.0.0.1:{own.port}",
                     "--companion", f"udpin:127.0.0.1:{port}", "--nav", nav, "--speed", str(speed))  # fmt: skip
    companion = _spawn("companion", "--connect", f"udpout:127.0.0.1:{port}", "--gcs", f"udpout:127.0.0.1:{via.port}",
                       *log)  # fmt: skip
    flight = Flight(via, own)
    t0 = time.monotonic()
    try:
        via.wait_for(lambda: via.of("ODOMETRY", 191), 120.0, "ODOMETRY from the companion")
        flight.phases["first ODOMETRY"] = time.monotonic() - t0
        if nav == "external":
            own.wait_for(lambda: any("flying on the companion" in x for _, x in own.texts()), 30.0,
                         "switch to the companion's estimate")  # fmt: skip
        via.upload(items)
        flight.phases["uploaded"] = time.monotonic() - t0
        via.command(mav.MAV_CMD_MISSION_START, 0, len(items) - 1)
        last = len(items) - 1
        reached = lambda seq: any(m.seq == seq for _, m in own.of("MISSION_ITEM_REACHED"))  # noqa: E731
        if kill_after_seq is not None:
            own.wait_for(lambda: reached(kill_after_seq), timeout_s, f"waypoint {kill_after_seq}")
            flight.t_killed = time.monotonic()
            companion.send_signal(signal.SIGTERM)  # it stops at once, and writes its log
        own.wait_for(lambda: reached(last), timeout_s, f"the last waypoint ({last})")
        flight.phases["last waypoint"] = time.monotonic() - t0
        time.sleep(1.0)
    finally:
        flight.outputs = [_end(companion), _end(vehicle)]
        via.close()
        own.close()
    return flight


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    folder = tmp_path_factory.mktemp("companion")
    f = fly(short_mission(), nav="external", kill_after_seq=2, record=folder)
    f.folder = folder
    return f


def test_the_ground_station_hears_the_vehicle_through_the_companion_and_its_odometry_at_25_hz(flight):
    via = flight.via
    beats = via.of("HEARTBEAT", 1)
    assert beats and all(m.get_srcSystem() == 1 and m.autopilot == mav.MAV_AUTOPILOT_PX4 for _, m in beats)
    assert via.of("MISSION_ITEM_REACHED", 1)  # the vehicle's own messages, forwarded (CRC-checked, so unchanged)
    t_first = via.of("ODOMETRY", 191)[0][0]
    assert flight.odometry_rate_hz(t_first + 1.0, flight.t_killed) >= 25.0
    odo = via.of("ODOMETRY", 191)[-1][1]
    assert (odo.frame_id, odo.child_frame_id) == (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD)
    assert odo.estimator_type == mav.MAV_ESTIMATOR_TYPE_VIO


def test_flying_on_the_companion_the_vehicle_reports_its_pose_within_1_5_m_and_2_deg(flight):
    t_first = flight.via.of("ODOMETRY", 191)[0][0]
    horiz, angle = flight.agreement(t_first + 1.0, flight.t_killed)
    assert len(horiz) > 100 and horiz.max() < 1.5 and np.percentile(angle, 95) < 2.0


def test_every_waypoint_is_reached_and_killing_the_companion_falls_back_within_half_a_second(flight):
    reached = {m.seq for _, m in flight.own.of("MISSION_ITEM_REACHED")}
    assert {0, 2, 3} <= reached  # takeoff, 15 m north on the companion's estimate, back on the own one
    t_last_odometry = max(t for t, _ in flight.via.of("ODOMETRY", 191))
    # (a loaded machine may stall the companion 0.5 s mid-flight too: that fallback and return are said as well)
    (t_fallback, text), = [(t, x) for t, x in flight.own.texts() if "lost" in x and t > flight.t_killed]
    assert 0.45 < t_fallback - t_last_odometry < 0.5 + 0.3, text  # 0.5 s timeout, plus a loaded machine's latency
    alts = [m.relative_alt * 1e-3 for t, m in flight.own.of("GLOBAL_POSITION_INT") if t > t_fallback]
    assert alts and min(alts) > 4.0 and max(alts) < 6.0  # it holds its altitude on its own estimate


def replay(tlog: Path, csv: Path) -> bytes:
    """The companion's pipeline on a tlog, in this process; returns its CSV log's bytes."""
    from vehicle_sim.companion.csvlog import CsvLog
    from vehicle_sim.companion.offline import run_tlog
    from vehicle_sim.companion.pipeline import Pipeline

    log = CsvLog(csv)
    run_tlog(tlog, Pipeline(on_imu=log.row))
    log.close()
    return csv.read_bytes()


def replay_vs_live(live_csv: Path, replay_csv: Path) -> tuple[float, float]:
    """(fraction of the live IMU times the replay has, largest horizontal distance between the two there, m)."""
    live = np.genfromtxt(live_csv, delimiter=",", names=True)
    rep = np.genfromtxt(replay_csv, delimiter=",", names=True)
    _, i_live, i_rep = np.intersect1d(live["t_s"], rep["t_s"], return_indices=True)
    horiz = np.hypot(rep["n_m"][i_rep] - live["n_m"][i_live], rep["e_m"][i_rep] - live["e_m"][i_live])
    return len(i_live) / len(live), float(np.nanmax(horiz))


def test_replaying_the_ground_stations_tlog_is_bit_identical_and_repeats_the_live_estimate(flight):
    tlog = flight.folder / "flight.tlog"
    first = replay(tlog, flight.folder / "replay1.csv")
    assert first == replay(tlog, flight.folder / "replay2.csv")
    covered, horiz_max_m = replay_vs_live(flight.folder / "live.csv", flight.folder / "replay1.csv")
    # loopback rarely drops a datagram; where one was lost between companion and ground station it shows here
    assert covered > 0.95 and horiz_max_m < 0.5


def _main() -> int:
    parser = argparse.ArgumentParser(description="fly a plan with vehicle-sim run + companion; print the figures")
    parser.add_argument("--plan", default=None, help="a mission file (default: the CI mission)")
    parser.add_argument("--nav", choices=("internal", "external"), default="external")
    parser.add_argument("--timeout", type=float, default=400.0)
    parser.add_argument("--speed", type=float, default=1.0)
    parser.add_argument("--stop-after", type=int, default=None, metavar="SEQ",
                        help="stop the companion once mission item SEQ is reached")
    parser.add_argument("--record", type=Path, default=None, metavar="DIR",
                        help="write flight.tlog and the companion's live.csv there, replay the tlog twice")
    args = parser.parse_args()
    from groundnav.formats.mission_file import load_mission

    items = load_mission(args.plan).items if args.plan else short_mission()
    if args.record:
        args.record.mkdir(parents=True, exist_ok=True)
    f = fly(items, nav=args.nav, kill_after_seq=args.stop_after, timeout_s=args.timeout, speed=args.speed,
            record=args.record)  # fmt: skip
    t0 = f.via.of("ODOMETRY", 191)[0][0] + 1.0
    t1 = f.via.of("ODOMETRY", 191)[-1][0]
    horiz, angle = f.agreement(t0, t1)
    reached = sorted({m.seq for _, m in f.own.of("MISSION_ITEM_REACHED")})
    print(f.phases)
    print("\n".join(text for _, text in f.own.texts() if text.startswith("Nav:")))
    for out in f.outputs:
        print("\n".join(out.splitlines()[-12:]))
    print(f"nav {args.nav}: reached {reached} of {len(items)} items; ODOMETRY {f.odometry_rate_hz(t0, t1):.1f} Hz at"
          f" the GCS over {t1 - t0:.0f} s; horizontal max {horiz.max():.2f} m p95 {np.percentile(horiz, 95):.2f} m;"
          f" attitude max {angle.max():.2f} deg p95 {np.percentile(angle, 95):.2f} deg")
    if f.t_killed is not None:
        t_last = max(t for t, _ in f.via.of("ODOMETRY", 191))
        lost = [t for t, x in f.own.texts() if "lost" in x and t > f.t_killed]
        print(f"fallback said {lost[0] - t_last:.3f} s after the last ODOMETRY" if lost else "no fallback said")
    if args.record:
        _compare_replays(args.record)
    return 0


def _compare_replays(folder: Path) -> None:
    """Replay flight.tlog twice with the CLI; print whether the logs are identical and how far from the live one."""
    logs = []
    for k in (1, 2):
        out = folder / f"replay{k}.csv"
        subprocess.run([*VEHICLE_SIM, "companion", "--replay", str(folder / "flight.tlog"), "--log", str(out)],
                       cwd=ROOT, check=True, capture_output=True, text=True)  # fmt: skip
        logs.append(out.read_bytes())
    covered, horiz_max_m = replay_vs_live(folder / "live.csv", folder / "replay1.csv")
    print(f"replays identical: {logs[0] == logs[1]}; the replay has {100 * covered:.1f} % of the live IMU times,"
          f" horizontally at most {horiz_max_m:.3f} m from the live estimate there")


if __name__ == "__main__":
    sys.exit(_main())
