"""`groundnav bench [--json PATH]`: the ground station's speed figures, medians over repeats.

A provider is a function ``measure() -> dict`` returning one repeat's figures
(floats, or one level of nested dicts of floats); the runner interleaves the
providers over the repeats and reports the median and the spread of each key.
Each component registers its provider in `PROVIDERS`. `vehicle_sim` has its own
bench; the two packages never import each other.

Key figures: ``telemetry_ingest_msgs_per_s`` (parse + telemetry update of a
realistic PX4 stream mix on one core; target >= 20,000), ``mission_upload_500_s``
(the transfer machines over raw loopback UDP; target < 1 s) and
``link_mission_upload_500_s`` (the same upload through the full link, station and
telemetry path the CLI uses, against a vehicle thread streaming telemetry) and
``link_ingest_msgs_per_s`` (datagrams over loopback UDP into the link's receive
thread and the telemetry store, wall clock) and ``ui_idle_cpu_fraction`` (the TUI
on a vehicle idling on the ground, fraction of one core; target < 0.05).
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

Figures = dict[str, float | dict[str, float]]

#: (component, "module:function") in the order they run within a round.
PROVIDERS: list[tuple[str, str]] = [
    ("telemetry", "groundnav.bench:measure_telemetry_ingest"),
    ("mission", "groundnav.protocol.bench_mission:measure"),
    ("link", "groundnav.bench:measure_link_mission_upload"),
    ("link", "groundnav.bench:measure_link_ingest"),
    ("ui", "groundnav.ui.bench:measure_ui_responsiveness"),
    ("ui", "groundnav.ui.bench:measure_ui_idle"),
]

_INGEST_MESSAGES = 20_000
_UPLOAD_ITEMS = 500


def _stream_frames(n_messages: int) -> bytes:
    """Frames of a PX4-like telemetry mix (attitude-heavy, as on a GCS link), from 1/1."""
    from groundnav.link import messages as mav

    mix = [
        ("ATTITUDE", 10, dict(time_boot_ms=1, roll=0.01, pitch=-0.02, yaw=1.5, rollspeed=0.0,
                              pitchspeed=0.0, yawspeed=0.0)),
        ("ATTITUDE_QUATERNION", 5, dict(time_boot_ms=1, q1=1.0, q2=0.0, q3=0.0, q4=0.0, rollspeed=0.0,
                                        pitchspeed=0.0, yawspeed=0.0)),
        ("GLOBAL_POSITION_INT", 5, dict(time_boot_ms=1, lat=473977419, lon=85455938, alt=493000,
                                        relative_alt=5000, vx=100, vy=-50, vz=0, hdg=9000)),
        ("LOCAL_POSITION_NED", 5, dict(time_boot_ms=1, x=1.0, y=2.0, z=-5.0, vx=1.0, vy=-0.5, vz=0.0)),
        ("VFR_HUD", 4, dict(airspeed=0.0, groundspeed=1.1, heading=90, throttle=50, alt=493.0, climb=0.0)),
        ("NAMED_VALUE_FLOAT", 15, dict(time_boot_ms=1, name="gps_p_tr", value=0.2)),
        ("ESTIMATOR_STATUS", 5, dict(time_usec=1, flags=831, vel_ratio=0.1, pos_horiz_ratio=0.2,
                                     pos_vert_ratio=0.1, mag_ratio=0.3, hagl_ratio=0.0, tas_ratio=0.0,
                                     pos_horiz_accuracy=0.5, pos_vert_accuracy=0.8)),
        ("GPS_RAW_INT", 1, dict(time_usec=1, fix_type=3, lat=473977419, lon=85455938, alt=493000, eph=80,
                                epv=120, vel=110, cog=9000, satellites_visible=12)),
        ("SYS_STATUS", 1, dict(onboard_control_sensors_present=0x1220FC2F,
                               onboard_control_sensors_enabled=0x1220FC2F,
                               onboard_control_sensors_health=0x1220FC2F, load=300, voltage_battery=16200,
                               current_battery=1200, battery_remaining=80, drop_rate_comm=0, errors_comm=0,
                               errors_count1=0, errors_count2=0, errors_count3=0, errors_count4=0)),
        ("HEARTBEAT", 1, dict(type=2, autopilot=12, base_mode=157, custom_mode=67371008, system_status=4,
                              mavlink_version=3)),
        ("EXTENDED_SYS_STATE", 1, dict(vtol_state=0, landed_state=2)),
        ("VIBRATION", 1, dict(time_usec=1, vibration_x=3.0, vibration_y=3.0, vibration_z=5.0, clipping_0=0,
                              clipping_1=0, clipping_2=0)),
        ("MISSION_CURRENT", 1, dict(seq=2, total=5, mission_state=3, mission_mode=1)),
    ]
    cycle = [mav.make(name, **fields) for name, weight, fields in mix for _ in range(weight)]
    encoder = mav.Encoder(1, 1)
    return b"".join(encoder.encode(cycle[i % len(cycle)]) for i in range(n_messages))


def measure_telemetry_ingest() -> Figures:
    """Parse a recorded byte stream and feed every message to a `TelemetryStore`, one thread.

    ``telemetry_ingest_msgs_per_s`` divides by the thread's CPU time, i.e. the rate one
    dedicated core sustains, so that other processes on a shared machine do not
    distort it; ``telemetry_ingest_wall_msgs_per_s`` is the wall-clock rate of the same run.
    """
    from groundnav.link.messages import Parser
    from groundnav.model.telemetry import TelemetryStore

    data = _stream_frames(_INGEST_MESSAGES)
    chunk = 2048  # about one UDP datagram burst
    parser = Parser()
    store = TelemetryStore()
    t0_wall = time.perf_counter()
    t0_cpu = time.thread_time()
    n = 0
    now = 0.0
    for i in range(0, len(data), chunk):
        for msg in parser.feed(data[i : i + chunk]):
            store.ingest(msg, now)
            n += 1
        now += 0.01
    cpu_s = time.thread_time() - t0_cpu
    wall_s = time.perf_counter() - t0_wall
    snap_t0 = time.thread_time()
    store.snapshot(1, now)
    snapshot_us = (time.thread_time() - snap_t0) * 1e6
    if n != _INGEST_MESSAGES or parser.bad_frames:
        raise RuntimeError(f"bench stream decoded {n} messages, {parser.bad_frames} bad frames")
    return {
        "telemetry_ingest_msgs_per_s": n / max(cpu_s, 1e-9),
        "telemetry_ingest_wall_msgs_per_s": n / wall_s,
        "telemetry_snapshot_us": snapshot_us,
    }


class _LoopbackVehicle:
    """A vehicle thread on 127.0.0.1:0: 50 Hz heartbeat + attitude, and the mission server."""

    def __init__(self) -> None:
        import socket
        import threading

        from groundnav.link import messages as mav
        from groundnav.protocol.mission_server import MissionServer

        self.server = MissionServer(capacity=_UPLOAD_ITEMS)
        self._mav = mav
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.005)
        self.url = f"udpout:127.0.0.1:{self._sock.getsockname()[1]}"
        self._encoder = mav.Encoder(1, 1)
        self._parser = mav.Parser()
        self._peer = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _send(self, msg) -> None:
        if self._peer is not None:
            self._sock.sendto(self._encoder.encode(msg), self._peer)

    def _run(self) -> None:
        mav = self._mav
        heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3,
                             mavlink_version=3)
        attitude = mav.make("ATTITUDE", time_boot_ms=0, roll=0.0, pitch=0.0, yaw=0.0, rollspeed=0.0,
                            pitchspeed=0.0, yawspeed=0.0)
        next_s = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_s:
                next_s = now + 0.02
                self._send(heartbeat)
                self._send(attitude)
            for out in self.server.on_tick(now):
                self._send(out)
            try:
                data, self._peer = self._sock.recvfrom(65535)
            except OSError:
                continue
            for msg in self._parser.feed(data):
                for out in self.server.on_message(msg, time.monotonic()):
                    self._send(out)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()


def measure_link_mission_upload() -> Figures:
    """A 500-item upload through `Station` (link thread, telemetry store, protocol driver)."""
    from groundnav.config import Config, with_overrides
    from groundnav.model.mission import waypoint
    from groundnav.protocol.mission import MissionUpload
    from groundnav.station import Station

    items = [waypoint(47.3977 + i * 1e-5, 8.5456, 10.0) for i in range(_UPLOAD_ITEMS)]
    vehicle = _LoopbackVehicle()
    try:
        config = with_overrides(Config(), link={"url": vehicle.url}, log={"enabled": False})
        with Station.open(config, log_name="bench") as station:
            if station.wait_vehicle(5.0) is None:
                raise RuntimeError("bench vehicle did not answer")
            t0 = time.perf_counter()
            result = station.run(MissionUpload(items, target_system=1, own_system=255), timeout_s=60.0)
            elapsed_s = time.perf_counter() - t0
    finally:
        vehicle.close()
    got = vehicle.server.lists[0]
    intact = result.ok and len(got) == len(items) and all(
        a.command == b.command and abs(a.lat_deg - b.lat_deg) < 1e-7 and abs(a.alt_m - b.alt_m) < 1e-6
        for a, b in zip(items, got)
    )
    return {"link_mission_upload_500_s": elapsed_s if intact else float("inf")}


def measure_link_ingest() -> Figures:
    """Wall-clock rate of the live link: 20,000 messages in 10-message UDP datagrams -> telemetry store."""
    import socket

    from groundnav.config import LinkConfig
    from groundnav.link import messages as mav
    from groundnav.link.mavlink_io import open_link
    from groundnav.model.telemetry import TelemetryStore

    frames = _stream_frames(_INGEST_MESSAGES)
    parser = mav.Parser()
    msgs = parser.feed(frames)
    encoder = mav.Encoder(1, 1)
    per_datagram = 10
    datagrams = [
        b"".join(encoder.encode(m) for m in msgs[i : i + per_datagram]) for i in range(0, len(msgs), per_datagram)
    ]
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.settimeout(5.0)
    link = open_link(LinkConfig(url=f"udpout:127.0.0.1:{vehicle.getsockname()[1]}"))
    try:
        store = TelemetryStore()
        link.subscribe(store.ingest)
        _, gcs = vehicle.recvfrom(65535)  # its first heartbeat gives us its address
        t0 = time.perf_counter()
        for i, datagram in enumerate(datagrams):
            vehicle.sendto(datagram, gcs)
            if i % 5 == 4:
                time.sleep(0.0002)  # pace below the socket buffer, as a radio would
        received, t_last = link.messages_received, time.perf_counter()
        while received < len(msgs) and time.perf_counter() - t_last < 0.5:  # until done or quiet
            if link.messages_received != received:
                received, t_last = link.messages_received, time.perf_counter()
            time.sleep(0.001)
        elapsed_s = t_last - t0
    finally:
        link.close()
        vehicle.close()
    return {
        "link_ingest_msgs_per_s": received / max(elapsed_s, 1e-9),
        "link_ingest_received_pct": 100.0 * received / len(msgs),
    }


def _flatten(fig: Figures) -> dict[tuple[str, ...], float]:
    flat: dict[tuple[str, ...], float] = {}
    for key, value in fig.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[(key, sub)] = float(v)
        else:
            flat[(key,)] = float(value)
    return flat


def _nest(flat: dict[tuple[str, ...], float]) -> Figures:
    out: Figures = {}
    for key, value in flat.items():
        if len(key) == 1:
            out[key[0]] = value
        else:
            out.setdefault(key[0], {})[key[1]] = value  # type: ignore[union-attr]
    return out


def run_bench(repeats: int, progress: Callable[[str], None] | None = None) -> dict:
    """Run every provider `repeats` times, interleaved, and summarise.

    Returns:
        The medians at top level (the documented keys), plus ``"spread"`` (max - min
        of each key over the repeats, same shape) and ``"repeats"``.
    """
    providers = []
    for name, spec in PROVIDERS:
        module_name, func_name = spec.split(":")
        providers.append((name, getattr(importlib.import_module(module_name), func_name)))
    samples: dict[tuple[str, ...], list[float]] = {}
    for r in range(repeats):
        for name, measure in providers:
            if progress is not None:
                progress(f"round {r + 1}/{repeats}: {name}")
            for key, value in _flatten(measure()).items():
                samples.setdefault(key, []).append(value)
    medians = {k: statistics.median(v) for k, v in samples.items()}
    spread = {k: max(v) - min(v) for k, v in samples.items()}
    return {**_nest(medians), "spread": _nest(spread), "repeats": repeats}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bench``."""
    parser = subparsers.add_parser("bench", help="measure the ground station's speed figures",
                                   description="Run the ground-station benchmarks; medians over repeats.")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON to PATH")
    parser.add_argument("--repeats", type=int, default=5, metavar="N", help="repeats per provider (default 5)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``groundnav bench``."""
    from groundnav.commands.common import CommandFailed
    from groundnav.formats.files import write_text_atomic

    if args.repeats < 1:
        raise CommandFailed(f"--repeats must be >= 1, got {args.repeats}")
    figures = run_bench(args.repeats, progress=lambda line: print(line, file=sys.stderr, flush=True))
    for key, value in figures.items():
        if isinstance(value, float):
            print(f"{key:34s} {value:12.4g}")
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(args.json, json.dumps(figures, indent=2) + "\n")
        except OSError as exc:
            raise CommandFailed(f"cannot write {args.json}: {exc}") from None
    return 0
