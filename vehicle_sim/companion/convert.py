"""Autopilot telemetry messages -> the estimator's samples: units and frames converted once, here.

MAVLink's sensor messages are already body FRD / NED, so only units change:
HIGHRES_IMU is m/s^2, rad/s, gauss; SCALED_IMU / RAW_IMU (ArduPilot's scaling)
are mG, mrad/s, mgauss; GPS_RAW_INT is degE7, mm, cm/s, cdeg; SCALED_PRESSURE
hPa (ISA pressure altitude, as PX4's ``baro_alt_meter``); OPTICAL_FLOW_RAD
integrated rad over us; DISTANCE_SENSOR cm. Times are the autopilot's own
(``time_usec`` / ``time_boot_ms``), passed in already as seconds by the caller
(`clock.py` decides what a time means).

An IMU message is one sample of the rates and specific force, and the stream
may be sparser and more irregular than the sensor (a loaded autopilot sends
50 Hz with holes of 0.3 s). The interval since the previous message is
integrated in full, never skipped (a skipped interval is motion the filter
never sees: in a turn, heading lost for good): up to `MAX_STEP_S` as one
window holding this sample; longer, in equal windows of at most `MAX_STEP_S`
whose values go linearly from the previous sample to this one.

A message is a value: the converter is duck-typed on pymavlink's field names,
so it never imports pymavlink. It keeps only what a message alone cannot say:
the previous IMU sample (an IMU window's length and start), the previous magnetometer
reading (HIGHRES_IMU repeats it between magnetometer samples) and the recent
fixes (GPS_RAW_INT carries no vertical velocity: it is the slope of the fixes'
altitudes over `VD_BASELINE_S`).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vehicle_sim.replay.logdata import RESTART_AFTER_GAP_S, pressure_to_alt_m
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

G0_MPS2 = 9.80665
#: HIGHRES_IMU ``fields_updated`` bits.
HIGHRES_MAG_BITS = 0x1C0
#: Longest IMU interval integrated, s: beyond it the IMU stream has a hole (the caller restarts).
MAX_IMU_DT_S = RESTART_AFTER_GAP_S
#: Longest window one IMU sample is held over, s; a longer interval is split (a 50 Hz stream is not).
MAX_STEP_S = 0.02
#: GPS_RAW_INT has no vertical velocity: the slope of the fixes' altitudes over this span, s.
VD_BASELINE_S = 1.0
#: MAV_SENSOR_ROTATION_PITCH_270: a downward-looking distance sensor.
DOWNWARD = 25
_UINT16_UNKNOWN = 65535


def _vec(*values: float) -> np.ndarray:
    v = np.array(values, dtype=float)
    v.flags.writeable = False
    return v


class Converter:
    """Turns one autopilot's sensor messages into samples.

    Args:
        gps_delay_s: the receiver's latency (GPS_RAW_INT's time is when the fix
            arrived, as PX4 stamps it; its epoch is this much earlier).
    """

    def __init__(self, gps_delay_s: float) -> None:
        self.gps_delay_s = gps_delay_s
        self._last_imu: ImuSample | None = None
        self.last_gyro_rad_s = np.zeros(3)  # ODOMETRY's body rates
        self._last_mag: tuple[float, float, float] | None = None
        self._last_fix: tuple | None = None
        self._fixes: deque[tuple[float, float]] = deque(maxlen=32)

    def reset(self) -> None:
        """Forget the history (after the autopilot's clock restarted)."""
        self.__init__(self.gps_delay_s)

    # ---------------------------------------------------------------- IMU
    def _imu(self, t_s: float, gyro: np.ndarray, accel: np.ndarray, temp_c: float) -> list[ImuSample]:
        """The IMU windows from the previous sample to this one (none for the first, or after a hole)."""
        last, self._last_imu = self._last_imu, ImuSample(t_s, 0.0, gyro, accel, temp_c)
        self.last_gyro_rad_s = gyro
        dt = t_s - last.t_s if last is not None else math.nan
        if not 0.0 < dt <= MAX_IMU_DT_S:
            return []  # the first sample, or after a hole: it only starts the next window
        n = math.ceil(round(dt / MAX_STEP_S, 6))  # (microsecond times: 20 ms is one window, not two)
        if n == 1:
            return [ImuSample(t_s, dt, gyro, accel, temp_c)]
        step = dt / n
        w = (np.arange(1, n + 1) - 0.5) / n  # each window's mean of the line from the previous sample to this one
        gyros = np.outer(1 - w, last.gyro_rad_s) + np.outer(w, gyro)
        accels = np.outer(1 - w, last.accel_mps2) + np.outer(w, accel)
        ends = [last.t_s + k * step for k in range(1, n)] + [t_s]
        return [ImuSample(t, step, _vec(*g), _vec(*a), temp_c) for t, g, a in zip(ends, gyros, accels, strict=True)]

    def highres_imu(self, msg, t_s: float) -> list:
        """HIGHRES_IMU: the IMU windows ending now, and a magnetometer sample when the field is new."""
        out: list = self._imu(t_s, _vec(msg.xgyro, msg.ygyro, msg.zgyro), _vec(msg.xacc, msg.yacc, msg.zacc),
                              float(msg.temperature))
        mag = (msg.xmag, msg.ymag, msg.zmag)
        if msg.fields_updated & HIGHRES_MAG_BITS and mag != self._last_mag:
            self._last_mag = mag
            out.append(MagSample(t_s, _vec(*mag)))
        return out

    def scaled_imu(self, msg, t_s: float) -> list:
        """SCALED_IMU or ArduPilot's RAW_IMU: mG, mrad/s, mgauss."""
        g = 1e-3 * G0_MPS2
        out: list = self._imu(t_s, _vec(msg.xgyro * 1e-3, msg.ygyro * 1e-3, msg.zgyro * 1e-3),
                              _vec(msg.xacc * g, msg.yacc * g, msg.zacc * g), 25.0)
        mag = (msg.xmag * 1e-3, msg.ymag * 1e-3, msg.zmag * 1e-3)
        if any(mag) and mag != self._last_mag:
            self._last_mag = mag
            out.append(MagSample(t_s, _vec(*mag)))
        return out

    # ---------------------------------------------------------------- aiding
    def gps_raw_int(self, msg, t_s: float) -> list:
        """GPS_RAW_INT: a fix, once (a stream faster than the receiver repeats it)."""
        if msg.fix_type < 2:
            return []
        key = (msg.lat, msg.lon, msg.alt, msg.vel, msg.cog, msg.fix_type)
        if key == self._last_fix:
            return []
        self._last_fix = key
        alt_m = msg.alt * 1e-3
        self._fixes.append((t_s, alt_m))
        speed = msg.vel * 1e-2 if msg.vel != _UINT16_UNKNOWN else 0.0
        course = math.radians(msg.cog * 1e-2) if msg.cog != _UINT16_UNKNOWN else 0.0
        eph = msg.h_acc * 1e-3 if msg.h_acc else (msg.eph * 1e-2 if msg.eph != _UINT16_UNKNOWN else 99.0)
        epv = msg.v_acc * 1e-3 if msg.v_acc else (msg.epv * 1e-2 if msg.epv != _UINT16_UNKNOWN else 99.0)
        sacc = msg.vel_acc * 1e-3 if msg.vel_acc else (0.5 if msg.vel != _UINT16_UNKNOWN else 99.0)
        vel = _vec(speed * math.cos(course), speed * math.sin(course), self._climb_down_mps(t_s))
        return [GpsSample(t_s, t_s - self.gps_delay_s, msg.lat * 1e-7, msg.lon * 1e-7, alt_m, vel,
                          int(msg.fix_type), int(msg.satellites_visible), eph, epv, sacc)]

    def _climb_down_mps(self, t_s: float) -> float:
        """Down velocity: least-squares slope of the fixes' altitudes over the last `VD_BASELINE_S`."""
        recent = [(t, a) for t, a in self._fixes if t_s - t <= VD_BASELINE_S]
        if len(recent) < 3:
            return 0.0
        t, a = np.array(recent).T
        t = t - t.mean()
        return float(-(t @ (a - a.mean())) / (t @ t))

    def scaled_pressure(self, msg, t_s: float) -> list:
        """SCALED_PRESSURE: hPa -> ISA pressure altitude."""
        pressure_pa = msg.press_abs * 100.0
        if not pressure_pa > 0.0:
            return []
        alt = float(pressure_to_alt_m(pressure_pa))
        return [BaroSample(t_s, alt, pressure_pa, msg.temperature * 1e-2)]

    def optical_flow_rad(self, msg, t_s: float) -> list:
        """OPTICAL_FLOW_RAD: integrated flow and the sensor's gyro over the window."""
        if msg.integration_time_us <= 0:
            return []
        gyro = _vec(msg.integrated_xgyro, msg.integrated_ygyro, msg.integrated_zgyro)
        return [FlowSample(t_s, msg.integration_time_us * 1e-6, _vec(msg.integrated_x, msg.integrated_y),
                           gyro if gyro.any() else None, int(msg.quality), float(msg.distance))]

    def distance_sensor(self, msg, t_s: float) -> list:
        """DISTANCE_SENSOR, downward only: cm -> m; out of its range is invalid."""
        if msg.orientation != DOWNWARD:
            return []
        d, lo, hi = msg.current_distance * 1e-2, msg.min_distance * 1e-2, msg.max_distance * 1e-2
        return [RangeSample(t_s, d, lo, hi, lo <= d <= hi and msg.signal_quality != 1)]


#: Message type -> (converter method, the field holding the time, its scale to s).
CONVERSIONS = {
    "HIGHRES_IMU": (Converter.highres_imu, "time_usec", 1e-6),
    "SCALED_IMU": (Converter.scaled_imu, "time_boot_ms", 1e-3),
    "RAW_IMU": (Converter.scaled_imu, "time_usec", 1e-6),
    "GPS_RAW_INT": (Converter.gps_raw_int, "time_usec", 1e-6),
    "SCALED_PRESSURE": (Converter.scaled_pressure, "time_boot_ms", 1e-3),
    "OPTICAL_FLOW_RAD": (Converter.optical_flow_rad, "time_usec", 1e-6),
    "DISTANCE_SENSOR": (Converter.distance_sensor, "time_boot_ms", 1e-3),
}


def message_time_s(msg) -> float | None:
    """The autopilot-clock time of any message that carries one, s (None otherwise)."""
    for field, scale in (("time_usec", 1e-6), ("time_boot_ms", 1e-3)):
        value = getattr(msg, field, None)
        if value is not None:
            return value * scale
    return None
