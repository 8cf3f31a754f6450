"""A synthetic flight (tests/nav/synth.py) as the telemetry an autopilot streams, written as a .tlog.

The messages carry the samples in MAVLink's units (the reverse of
``vehicle_sim.companion.convert``), so a conversion bug shows as an estimate
far from the synthetic truth. Link faults are applied to the message list:
loss, adjacent swaps (reordering), duplicates, a reboot (clock back to 0), a
GPS that stops, a slower IMU stream, an IMU stream that stalls (a loaded autopilot).
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass

import numpy as np

from tests.nav.synth import HOME, SynthFlight, SynthOptions, make_flight
from vehicle_sim.mavlink.wire import Encoder, mav
from vehicle_sim.replay.logdata import alt_to_pressure_pa
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

T0_UNIX_S = 1.7e9


@dataclass
class LinkFaults:
    imu_every: int = 1  # 1: 250 Hz, 5: 50 Hz
    imu_stall: tuple[float, float] | None = None  # (every s, for s): no HIGHRES_IMU for a while
    loss: float = 0.0
    reorder: float = 0.0
    duplicate: float = 0.0
    reboot_at_s: float | None = None
    gps_stop_at_s: float | None = None
    seed: int = 1


def messages(flight: SynthFlight, faults: LinkFaults) -> list[tuple[float, object]]:
    """(arrival time on the companion, message) in arrival order."""
    out: list[tuple[float, object]] = []
    boot0 = 0.0
    imu_k = 0
    last_mag = np.zeros(3)
    mag_new = False

    def t_boot(t: float) -> float:
        return t - boot0 if faults.reboot_at_s is None or t < faults.reboot_at_s else t - faults.reboot_at_s

    next_hb = 0.0
    next_ap = 0.0
    for s in flight.samples:
        t = s.t_s
        tb = t_boot(t)
        if t >= next_hb:
            out.append((t, mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 4, 3)))
            out.append((t, mav.MAVLink_gps_global_origin_message(
                int(HOME.lat_deg * 1e7), int(HOME.lon_deg * 1e7), int(HOME.alt_amsl_m * 1e3), int(tb * 1e6))))
            next_hb = t + 1.0
        if t >= next_ap:
            k = min(int(round(t / 0.004)), len(flight.t_s) - 1)
            q, p, v = flight.q_wxyz[k], flight.pos_ned_m[k], flight.vel_ned_mps[k]
            out.append((t, mav.MAVLink_attitude_quaternion_message(int(tb * 1e3), *q, 0, 0, 0, [0, 0, 0, 0])))
            out.append((t, mav.MAVLink_local_position_ned_message(int(tb * 1e3), *p, *v)))
            next_ap = t + 0.1
        if isinstance(s, MagSample):
            last_mag, mag_new = s.field_body_gauss, True
        elif isinstance(s, ImuSample):
            imu_k += 1
            if imu_k % faults.imu_every or (faults.imu_stall and t % faults.imu_stall[0] < faults.imu_stall[1]):
                continue
            bits = 0x3F | (0x1C0 if mag_new else 0)
            mag_new = False
            out.append((t, mav.MAVLink_highres_imu_message(
                int(round(tb * 1e6)), *s.accel_mps2, *s.gyro_rad_s, *last_mag, 0.0, 0.0, 0.0, 25.0, bits, 0)))
        elif isinstance(s, BaroSample):
            p_hpa = float(alt_to_pressure_pa(s.alt_m)) / 100.0
            out.append((t, mav.MAVLink_scaled_pressure_message(int(round(tb * 1e3)), p_hpa, 0.0, 2500)))
        elif isinstance(s, GpsSample):
            if faults.gps_stop_at_s is not None and t >= faults.gps_stop_at_s:
                continue
            vn, ve, _ = s.vel_ned_mps
            cog = math.degrees(math.atan2(ve, vn)) % 360.0
            out.append((t, mav.MAVLink_gps_raw_int_message(
                int(round(tb * 1e6)), 3, int(round(s.lat_deg * 1e7)), int(round(s.lon_deg * 1e7)),
                int(round(s.alt_amsl_m * 1e3)), int(s.eph_m * 100), int(s.epv_m * 100),
                int(round(math.hypot(vn, ve) * 100)), int(round(cog * 100)) % 36000, s.satellites, 0,
                int(s.eph_m * 1e3), int(s.epv_m * 1e3), int(s.sacc_mps * 1e3), 0, 0)))
        elif isinstance(s, FlowSample):
            g = s.integrated_gyro_rad
            out.append((t, mav.MAVLink_optical_flow_rad_message(
                int(round(tb * 1e6)), 0, int(round(s.integration_time_s * 1e6)), *s.integrated_flow_rad, *g,
                2500, s.quality, 0, s.distance_m)))
        elif isinstance(s, RangeSample):
            out.append((t, mav.MAVLink_distance_sensor_message(
                int(round(tb * 1e3)), int(s.min_distance_m * 100), int(s.max_distance_m * 100),
                int(round(s.distance_m * 100)), mav.MAV_DISTANCE_SENSOR_LASER, 0, 25, 255, 0, 0,
                [0, 0, 0, 0], 100 if s.valid else 0)))
    return _faulty(out, faults)


def _faulty(out: list, f: LinkFaults) -> list:
    rng = np.random.default_rng(f.seed)
    kept = [m for m in out if not (f.loss and rng.random() < f.loss)]
    if f.duplicate:
        kept = [m for item in kept for m in ([item, item] if rng.random() < f.duplicate else [item])]
    if f.reorder:
        for i in range(len(kept) - 1):
            if rng.random() < f.reorder:
                kept[i], kept[i + 1] = kept[i + 1], kept[i]
    return kept


def write_tlog(path, msgs: list) -> None:
    """Records as groundnav writes them: 8-byte big-endian us since the epoch, then the frame."""
    enc = Encoder(1, 1)
    with open(path, "wb") as f:
        for t, m in msgs:
            f.write(struct.pack(">Q", int((T0_UNIX_S + t) * 1e6) >> 2 << 2) + enc.pack(m))


@functools.cache
def flight(duration_s: float = 40.0) -> SynthFlight:
    """The synthetic flight (deterministic), made once per process and duration: read it, never change it."""
    return make_flight(SynthOptions(duration_s=duration_s, flow=True))


def make_tlog(path, faults: LinkFaults | None = None, duration_s: float = 40.0) -> SynthFlight:
    fl = flight(duration_s)
    write_tlog(path, messages(fl, faults or LinkFaults()))
    return fl
