"""Telemetry ingest: parse a recorded PX4-like stream into the telemetry store, one thread.

``telemetry_ingest_msgs_per_s`` (target >= 20,000 on one core), its wall-clock twin,
and ``telemetry_snapshot_us``.
"""

from __future__ import annotations

import time

from bench_harness import Figures

INGEST_MESSAGES = 20_000


def stream_frames(n_messages: int) -> bytes:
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

    data = stream_frames(INGEST_MESSAGES)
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
    if n != INGEST_MESSAGES or parser.bad_frames:
        raise RuntimeError(f"bench stream decoded {n} messages, {parser.bad_frames} bad frames")
    return {
        "telemetry_ingest_msgs_per_s": n / max(cpu_s, 1e-9),
        "telemetry_ingest_wall_msgs_per_s": n / wall_s,
        "telemetry_snapshot_us": snapshot_us,
    }
