"""Sensor sample types: the one thing the world and the flight computer share.

The flight computer sees the world only through these, as a real board sees its
drivers, so `nav/`, `control/` and `autopilot/` never import `world/`. Real-log
replay produces the same types.

Conventions (see docs/estimator.md section 0): body frame FRD, world
frame NED, SI units, magnetic field in gauss. ``t_s`` is the flight computer's
clock (seconds since boot) at which the sample becomes available to it; for
every sensor but GPS that is also the time it measured. A GPS sample arrives
late and carries the time it measured in ``t_pps_s``.

Vectors are read-only float64 numpy arrays of fixed shape; the dataclasses are
frozen, so a sample is never changed after it is emitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One IMU window, integrate-and-dump (delta-angle / delta-velocity semantics).

    Attributes:
        t_s: end of the averaging window, s.
        dt_s: window length, s (4 ms at 250 Hz).
        gyro_rad_s: mean body rate over the window, FRD, rad/s, shape (3,).
        accel_mps2: mean specific force over the window, FRD, m/s^2, shape (3,);
            reads about [0, 0, -9.81] at rest.
        temperature_c: sensor temperature, deg C.
    """

    t_s: float
    dt_s: float
    gyro_rad_s: np.ndarray
    accel_mps2: np.ndarray
    temperature_c: float = 25.0


@dataclass(frozen=True, slots=True)
class MagSample:
    """Magnetometer reading.

    Attributes:
        t_s: sample time, s.
        field_body_gauss: measured field in the body frame FRD, gauss, shape (3,).
    """

    t_s: float
    field_body_gauss: np.ndarray


@dataclass(frozen=True, slots=True)
class GpsSample:
    """A GNSS navigation solution, delivered after the receiver's latency.

    Attributes:
        t_s: arrival time on the flight computer's clock, s.
        t_pps_s: the epoch the solution is valid at, aligned to the PPS edge, s
            (``t_s - t_pps_s`` is the latency the estimator compensates).
        lat_deg, lon_deg: WGS-84 geodetic position, degrees.
        alt_amsl_m: altitude above mean sea level, m.
        vel_ned_mps: velocity NED, m/s, shape (3,).
        fix_type: MAVLink GPS_FIX_TYPE (0 none, 2 2D, 3 3D, ...).
        satellites: satellites used.
        eph_m, epv_m: reported horizontal / vertical position accuracy (1 sigma), m.
        sacc_mps: reported speed accuracy (1 sigma), m/s.
    """

    t_s: float
    t_pps_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_mps: np.ndarray
    fix_type: int
    satellites: int
    eph_m: float
    epv_m: float
    sacc_mps: float


@dataclass(frozen=True, slots=True)
class BaroSample:
    """Barometer reading.

    Attributes:
        t_s: sample time, s.
        alt_m: barometric (pressure) altitude, m; its datum drifts, so the
            estimator treats it as height plus a slowly varying bias.
        pressure_pa: static pressure, Pa.
        temperature_c: sensor temperature, deg C.
    """

    t_s: float
    alt_m: float
    pressure_pa: float
    temperature_c: float = 25.0


@dataclass(frozen=True, slots=True)
class FlowSample:
    """Integrated optical flow, as PX4FLOW / MAVLink OPTICAL_FLOW_RAD report it.

    A right-handed rotation of the sensor about +x gives positive x flow;
    translation along +y gives negative x flow (MAVLink convention).

    Attributes:
        t_s: end of the integration window, s.
        integration_time_s: window length, s.
        integrated_flow_rad: accumulated flow angles about x and y, rad, shape (2,).
        integrated_gyro_rad: the sensor's own gyro integrals about x, y, z, rad,
            shape (3,), or None when the sensor has no gyro (PMW3901-like).
        quality: 0 (invalid) to 255.
        distance_m: range along the boresight from the flow module's own
            range sensor, m; negative when unknown.
    """

    t_s: float
    integration_time_s: float
    integrated_flow_rad: np.ndarray
    integrated_gyro_rad: np.ndarray | None
    quality: int
    distance_m: float = -1.0


@dataclass(frozen=True, slots=True)
class RangeSample:
    """Downward range finder reading.

    Attributes:
        t_s: sample time, s.
        distance_m: measured distance along the body z axis, m.
        min_distance_m, max_distance_m: the sensor's valid range, m.
        valid: False when out of range or dropped out.
    """

    t_s: float
    distance_m: float
    min_distance_m: float
    max_distance_m: float
    valid: bool


@dataclass(frozen=True, slots=True)
class BatterySample:
    """Power-module reading (voltage and current ADC, with the monitor's state of charge).

    Attributes:
        t_s: sample time, s.
        voltage_v: pack voltage, V.
        current_a: pack current, A.
        remaining: state of charge 0-1 (-1 when unknown).
    """

    t_s: float
    voltage_v: float
    current_a: float
    remaining: float = -1.0


Sample = ImuSample | MagSample | GpsSample | BaroSample | FlowSample | RangeSample | BatterySample
