"""Bench provider for `vehicle-sim bench`: what the companion costs a Pi-class computer.

``companion_cpu_fraction``: CPU seconds per second of autopilot telemetry for
the whole live path bar the sockets: decoding the frames, the pipeline with
HIGHRES_IMU at 250 Hz (plus GPS_RAW_INT 10 Hz, SCALED_PRESSURE 25 Hz and the
comparison streams), ODOMETRY at 30 Hz and the health messages at 5 Hz packed
for the wire. The telemetry is a vehicle at rest (the filter's cost per IMU
sample does not depend on motion), made once, untimed. Target: < 0.1.
"""

from __future__ import annotations

import time

import numpy as np

DATA_S = 4.0
IMU_HZ = 250.0
_frames: list[bytes] | None = None


def telemetry(duration_s: float = DATA_S) -> list[bytes]:
    """Wire frames of `duration_s` of a resting vehicle's streams, in time order."""
    from vehicle_sim import geodesy
    from vehicle_sim.mavlink.wire import Encoder, mav

    home = geodesy.Home()
    field = np.array(geodesy.home_magnetic_field(home).field_ned_gauss)
    rng = np.random.default_rng(0)
    enc = Encoder(1, 1)
    out = [enc.pack(mav.MAVLink_gps_global_origin_message(int(home.lat_deg * 1e7), int(home.lon_deg * 1e7),
                                                          int(home.alt_amsl_m * 1e3), 0))]
    p_hpa = 101325.0 * (1.0 - 2.25577e-5 * home.alt_amsl_m) ** 5.25588 / 100.0
    for k in range(1, int(duration_s * IMU_HZ)):
        t_us = int(k * 1e6 / IMU_HZ)
        g, a = rng.normal(0, 1e-3, 3), np.array([0.0, 0.0, -9.80665]) + rng.normal(0, 0.02, 3)
        m = field + rng.normal(0, 1e-3, 3)
        out.append(enc.pack(mav.MAVLink_highres_imu_message(t_us, *a, *g, *m, p_hpa, 0, 0, 25.0,
                                                             0x1FF if k % 5 == 0 else 0x3F, 0)))
        if k % 10 == 0:
            out.append(enc.pack(mav.MAVLink_scaled_pressure_message(t_us // 1000, p_hpa + rng.normal(0, 0.01), 0, 2500)))
        if k % 25 == 0:
            out.append(enc.pack(mav.MAVLink_gps_raw_int_message(
                t_us, 3, int(home.lat_deg * 1e7) + int(rng.integers(-3, 3)), int(home.lon_deg * 1e7),
                int(home.alt_amsl_m * 1e3), 80, 120, 0, 0, 12, 0, 800, 1200, 200, 0, 0)))
        if k % 8 == 0:
            out.append(enc.pack(mav.MAVLink_attitude_quaternion_message(t_us // 1000, 1, 0, 0, 0, 0, 0, 0,
                                                                        [0, 0, 0, 0])))
            out.append(enc.pack(mav.MAVLink_local_position_ned_message(t_us // 1000, 0, 0, 0, 0, 0, 0)))
    return out


def measure() -> dict[str, float]:
    """One repeat: the live path over `DATA_S` of telemetry, CPU time per telemetry second.

    The first call in a process runs the same path once untimed, so numba's kernel
    loading (or compiling) is not counted and nothing else is: a warm-up that ran a
    filter of its own left the first timed repeat still loading the kernels only the
    pipeline calls, at twice the cost.
    """
    global _frames
    if _frames is None:  # once per process: telemetry made, kernels loaded
        _frames = telemetry()
        _cpu_s(_frames)
    return {"companion_cpu_fraction": _cpu_s(_frames) / DATA_S}


def _cpu_s(frames: list[bytes]) -> float:
    """CPU seconds of the whole live path (decode, pipeline, ODOMETRY, health) over `frames`."""
    from vehicle_sim.companion import publish
    from vehicle_sim.companion.link import MAV_COMP_ID_ONBOARD_COMPUTER
    from vehicle_sim.companion.pipeline import Pipeline
    from vehicle_sim.mavlink.wire import Decoder, Encoder

    pipeline = Pipeline(profile="sim")
    decoder = Decoder()
    enc = Encoder(1, MAV_COMP_ID_ONBOARD_COMPUTER)
    next_odom = next_health = 0.0
    odom = None
    start = time.process_time()
    for data in frames:
        for msg in decoder.decode_datagram(data):
            pipeline.handle(msg)
        t = pipeline.t_s
        if t >= next_odom:
            next_odom = t + 1.0 / 30.0
            odom = publish.odometry(pipeline, int(t * 1e6))
            if odom is not None:
                enc.pack(odom)
        if t >= next_health:
            next_health = t + 0.2
            for m in publish.health(pipeline, int(t * 1e6)):
                enc.pack(m)
    cpu_s = time.process_time() - start
    if odom is None:
        raise RuntimeError("companion bench: no ODOMETRY at the end of the bench telemetry (the filter did not align)")
    return cpu_s
