"""`groundnav bench [--json PATH]`: the ground station's speed figures, medians over repeats.

A provider is a function ``measure() -> dict`` returning one repeat's figures
(floats, or one level of nested dicts of floats); the runner interleaves the
providers over the repeats and reports the median and the spread of each key.
Each component registers its provider in `PROVIDERS`. `vehicle_sim` has its own
bench; the two packages never import each other.

Key figures: ``telemetry_ingest_msgs_per_s`` (parse + telemetry update of a
realistic PX4 stream mix on one core; target >= 20,000).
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
]

_INGEST_MESSAGES = 20_000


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
    """Parse a recorded byte stream and feed every message to a `TelemetryStore`, one core."""
    from groundnav.link.messages import Parser
    from groundnav.model.telemetry import TelemetryStore

    data = _stream_frames(_INGEST_MESSAGES)
    chunk = 2048  # about one UDP datagram burst
    parser = Parser()
    store = TelemetryStore()
    t0 = time.perf_counter()
    n = 0
    now = 0.0
    for i in range(0, len(data), chunk):
        for msg in parser.feed(data[i : i + chunk]):
            store.ingest(msg, now)
            n += 1
        now += 0.01
    dt = time.perf_counter() - t0
    snap_t0 = time.perf_counter()
    store.snapshot(1, now)
    snapshot_us = (time.perf_counter() - snap_t0) * 1e6
    if n != _INGEST_MESSAGES or parser.bad_frames:
        raise RuntimeError(f"bench stream decoded {n} messages, {parser.bad_frames} bad frames")
    return {"telemetry_ingest_msgs_per_s": n / dt, "telemetry_snapshot_us": snapshot_us}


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

    if args.repeats < 1:
        raise CommandFailed(f"--repeats must be >= 1, got {args.repeats}")
    figures = run_bench(args.repeats, progress=lambda line: print(line, file=sys.stderr, flush=True))
    for key, value in figures.items():
        if isinstance(value, float):
            print(f"{key:32s} {value:14.1f}")
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            raise CommandFailed(f"cannot write {args.json}: {exc}") from None
    return 0
