"""Telemetry message builders: one vehicle snapshot -> one MAVLink message each.

Every builder returns None when the vehicle has nothing to report (no global
position yet, no home, no flow sensor), as PX4's streams stay silent then.
Integer fields go through :func:`_int`, so a NaN or out-of-range value can never
raise or wrap; it is clamped or replaced by the field's "unknown" value.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from vehicle_sim.mavlink import health_wire
from vehicle_sim.mavlink.vehicle import SensorHealth, VehicleSnapshot
from vehicle_sim.mavlink.wire import Message, mav

# SYS_STATUS bits for what this vehicle always has when running.
_ALWAYS = (
    mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)
_EXTENSION_USED = 0x80000000


def _int(value: float, lo: int, hi: int, unknown: int | None = None) -> int:
    """``round(value)`` clamped to [lo, hi]; NaN/inf give ``unknown`` (default lo)."""
    if not math.isfinite(value):
        return lo if unknown is None else unknown
    return int(min(max(round(value), lo), hi))


def _ms(t_s: float) -> int:
    return _int(t_s * 1e3, 0, 2**32 - 1)


def _us(t_s: float) -> int:
    return _int(t_s * 1e6, 0, 2**63 - 1)


def _e7(deg: float) -> int:
    return _int(deg * 1e7, -(2**31), 2**31 - 1, 0)


def _cdeg_heading(rad: float) -> int:
    """Heading 0..35999 cdeg from a yaw in rad."""
    if not math.isfinite(rad):
        return 65535
    return int(round(math.degrees(rad) * 100)) % 36000


def sensor_bits(
    health: SensorHealth, position_ok: bool, fence_enabled: bool = False, fence_breached: bool = False
) -> tuple[int, int, int]:
    """SYS_STATUS (present, enabled, health) as PX4 fills them.

    Args:
        health: the vehicle's sensor verdicts.
        position_ok: the estimate has a usable global position (GPS health bit,
            which MAVSDK reads as ``is_global_position_ok``).
        fence_enabled: the geofence is in force (GEOFENCE present and enabled).
        fence_breached: the estimate breaches it (GEOFENCE health bit cleared).
    """
    present = (
        mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
        | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
        | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | mav.MAV_SYS_STATUS_SENSOR_GPS
        | mav.MAV_SYS_STATUS_AHRS
        | mav.MAV_SYS_STATUS_SENSOR_BATTERY
        | mav.MAV_SYS_STATUS_PREARM_CHECK
        | _ALWAYS
    )
    if health.flow_present:
        present |= mav.MAV_SYS_STATUS_SENSOR_OPTICAL_FLOW
    if health.range_present:
        present |= mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION
    if fence_enabled:
        present |= mav.MAV_SYS_STATUS_GEOFENCE
    # Without a fence the bit still reads healthy: MAVProxy shows "breached" otherwise.
    ok = _ALWAYS | (0 if fence_breached else mav.MAV_SYS_STATUS_GEOFENCE)
    for flag, bit in (
        (health.gyro_ok, mav.MAV_SYS_STATUS_SENSOR_3D_GYRO),
        (health.accel_ok, mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
        (health.mag_ok, mav.MAV_SYS_STATUS_SENSOR_3D_MAG),
        (health.baro_ok, mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
        (health.gps_ok and position_ok, mav.MAV_SYS_STATUS_SENSOR_GPS),
        (health.flow_present and health.flow_ok, mav.MAV_SYS_STATUS_SENSOR_OPTICAL_FLOW),
        (health.range_present and health.range_ok, mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION),
        (health.ahrs_ok, mav.MAV_SYS_STATUS_AHRS),
        (health.battery_ok, mav.MAV_SYS_STATUS_SENSOR_BATTERY),
        (health.prearm_ok, mav.MAV_SYS_STATUS_PREARM_CHECK),
    ):
        if flag:
            ok |= bit
    present |= _EXTENSION_USED
    return present, present, ok | _EXTENSION_USED


def sys_status(s: VehicleSnapshot) -> Message:
    """SYS_STATUS: sensor bits, battery, load."""
    present, enabled, health = sensor_bits(s.health, s.position_valid, s.fence_enabled, s.fence_breached)
    b = s.battery
    return mav.MAVLink_sys_status_message(
        present, enabled, health, 200,
        _int(b.voltage_v * 1e3, 0, 65534, 65535),
        _int(b.current_a * 100, -1, 32767, -1),
        _int(b.remaining_pct, -1, 100, -1),
        0, 0, 0, 0, 0, 0,
    )  # fmt: skip


def heading_of(s: VehicleSnapshot) -> int:
    """GLOBAL_POSITION_INT ``hdg``, cdeg."""
    return _cdeg_heading(s.yaw_rad)


def global_position_int(s: VehicleSnapshot) -> Message | None:
    """GLOBAL_POSITION_INT from the estimate (None without a global position)."""
    if not s.position_valid:
        return None
    vn, ve, vd = s.vel_ned_mps
    return mav.MAVLink_global_position_int_message(
        _ms(s.t_boot_s), _e7(s.lat_deg), _e7(s.lon_deg),
        _int(s.alt_amsl_m * 1e3, -(2**31), 2**31 - 1, 0),
        _int(s.alt_rel_m * 1e3, -(2**31), 2**31 - 1, 0),
        _int(vn * 100, -32768, 32767, 0), _int(ve * 100, -32768, 32767, 0),
        _int(vd * 100, -32768, 32767, 0), heading_of(s),
    )  # fmt: skip


def local_position_ned(s: VehicleSnapshot) -> Message | None:
    """LOCAL_POSITION_NED about the estimator origin."""
    if not s.position_valid:
        return None
    return mav.MAVLink_local_position_ned_message(_ms(s.t_boot_s), *s.pos_ned_m, *s.vel_ned_mps)


def attitude(s: VehicleSnapshot) -> Message:
    """ATTITUDE (Euler, rad) with body rates."""
    return mav.MAVLink_attitude_message(
        _ms(s.t_boot_s), s.roll_rad, s.pitch_rad, s.yaw_rad, *s.rates_body_rad_s
    )


def attitude_quaternion(s: VehicleSnapshot) -> Message:
    """ATTITUDE_QUATERNION, q1..q4 = w, x, y, z."""
    return mav.MAVLink_attitude_quaternion_message(
        _ms(s.t_boot_s), *s.q_wxyz, *s.rates_body_rad_s, [0.0, 0.0, 0.0, 0.0]
    )


def gps_raw_int(s: VehicleSnapshot) -> Message:
    """GPS_RAW_INT: the receiver, not the estimate."""
    g = s.gps
    has_fix = g.fix_type >= 2
    return mav.MAVLink_gps_raw_int_message(
        _us(s.t_boot_s), _int(g.fix_type, 0, 6, 0),
        _e7(g.lat_deg) if has_fix else 0, _e7(g.lon_deg) if has_fix else 0,
        _int(g.alt_amsl_m * 1e3, -(2**31), 2**31 - 1, 0) if has_fix else 0,
        _int(g.eph_m * 100, 0, 65534, 65535), _int(g.epv_m * 100, 0, 65534, 65535),
        _int(g.speed_mps * 100, 0, 65534, 65535), _int(g.course_deg * 100, 0, 35999, 65535),
        _int(g.satellites, 0, 254, 255), 0,
        _int(g.eph_m * 1e3, 0, 2**32 - 1, 0), _int(g.epv_m * 1e3, 0, 2**32 - 1, 0),
        _int(g.speed_acc_mps * 1e3, 0, 2**32 - 1, 0), 0, 0,
    )  # fmt: skip


def extended_sys_state(s: VehicleSnapshot) -> Message:
    """EXTENDED_SYS_STATE: landed state (MAVSDK's in_air/landed_state)."""
    return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, int(s.landed_state))


def home_position(s: VehicleSnapshot) -> Message | None:
    """HOME_POSITION, once home is set."""
    h = s.home
    if h is None:
        return None
    return mav.MAVLink_home_position_message(
        _e7(h.lat_deg), _e7(h.lon_deg), _int(h.alt_amsl_m * 1e3, -(2**31), 2**31 - 1, 0),
        *h.pos_ned_m, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, _us(s.t_boot_s),
    )  # fmt: skip


def gps_global_origin(s: VehicleSnapshot) -> Message | None:
    """GPS_GLOBAL_ORIGIN: where LOCAL_POSITION_NED's (0, 0, 0) is (None before the estimator has an origin)."""
    if s.origin_lla is None:
        return None
    lat, lon, alt = s.origin_lla
    return mav.MAVLink_gps_global_origin_message(
        _e7(lat), _e7(lon), _int(alt * 1e3, -(2**31), 2**31 - 1, 0), _us(s.t_boot_s)
    )


def battery_status(s: VehicleSnapshot) -> Message:
    """BATTERY_STATUS with per-cell voltages (MAVSDK sums them)."""
    b = s.battery
    cells = max(1, min(b.cells, 10))
    cell_mv = _int(b.voltage_v / cells * 1e3, 0, 65534, 65535)
    volts = [cell_mv] * cells + [65535] * (10 - cells)
    return mav.MAVLink_battery_status_message(
        0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767, volts,
        _int(b.current_a * 100, -1, 32767, -1), _int(b.consumed_mah, -1, 2**31 - 1, -1), -1,
        _int(b.remaining_pct, -1, 100, -1),
    )  # fmt: skip


def vfr_hud(s: VehicleSnapshot) -> Message:
    """VFR_HUD: ground speed, heading, throttle, AMSL altitude, climb rate.

    Before the estimate has an origin the altitude is the barometer's, as PX4 falls
    back to it: VFR_HUD has no "unknown" altitude, and a NaN there stops MAVProxy's
    main loop (its "GPS lock at %u meters").
    """
    vn, ve, vd = s.vel_ned_mps
    speed = math.hypot(vn, ve)
    heading_deg = _cdeg_heading(s.yaw_rad) // 100 if math.isfinite(s.yaw_rad) else 0
    alt_m = next((a for a in (s.alt_amsl_m, s.sensors.pressure_alt_m) if math.isfinite(a)), 0.0)
    return mav.MAVLink_vfr_hud_message(speed, speed, heading_deg, _int(s.throttle_pct, 0, 100), alt_m, -vd)


def estimator_status(s: VehicleSnapshot) -> Message | None:
    """ESTIMATOR_STATUS from the filter's health summary; none until the filter knows
    its accuracy (MAVLink gives these floats no "unknown" value)."""
    e = s.estimator
    if not (math.isfinite(e.pos_horiz_accuracy_m) and math.isfinite(e.pos_vert_accuracy_m)):
        return None
    return health_wire.estimator_status(e, _us(s.t_boot_s))


def named_value_floats(s: VehicleSnapshot) -> list[Message]:
    """Per aiding source: ``<src>_tr``, ``<src>_inn``, ``<src>_ivar``."""
    return health_wire.named_value_floats(s.estimator, _ms(s.t_boot_s))


def highres_imu(s: VehicleSnapshot) -> Message:
    """HIGHRES_IMU: raw accel, gyro, mag, pressure, temperature, at the IMU sample's own time (as PX4)."""
    r = s.sensors
    return mav.MAVLink_highres_imu_message(
        _us(r.imu_t_s), *r.accel_mps2, *r.gyro_rad_s, *r.mag_gauss,
        r.pressure_hpa, 0.0, r.pressure_alt_m, r.temperature_c, 0x1BFF, 0,
    )  # fmt: skip


def scaled_pressure(s: VehicleSnapshot) -> Message:
    """SCALED_PRESSURE (hPa, cdegC)."""
    r = s.sensors
    return mav.MAVLink_scaled_pressure_message(
        _ms(s.t_boot_s), r.pressure_hpa, 0.0, _int(r.temperature_c * 100, -32768, 32767, 0)
    )


def optical_flow_rad(s: VehicleSnapshot) -> Message | None:
    """OPTICAL_FLOW_RAD from the latest flow window (None without a flow sensor)."""
    f = s.flow
    if f is None:
        return None
    return mav.MAVLink_optical_flow_rad_message(
        _us(s.t_boot_s), 0, _int(f.integration_time_s * 1e6, 0, 2**32 - 1),
        *f.integrated_xy_rad, *f.integrated_gyro_xyz_rad,
        _int(s.sensors.temperature_c * 100, -32768, 32767, 0), _int(f.quality, 0, 255), 0,
        f.distance_m if math.isfinite(f.distance_m) else -1.0,
    )  # fmt: skip


def distance_sensor(s: VehicleSnapshot) -> Message | None:
    """DISTANCE_SENSOR, downward (None without a range finder)."""
    r = s.range
    if r is None:
        return None
    current = r.distance_m if r.valid else r.max_distance_m + 0.01
    return mav.MAVLink_distance_sensor_message(
        _ms(s.t_boot_s), _int(r.min_distance_m * 100, 0, 65535), _int(r.max_distance_m * 100, 0, 65535),
        _int(current * 100, 0, 65535), mav.MAV_DISTANCE_SENSOR_LASER, 0, mav.MAV_SENSOR_ROTATION_PITCH_270,
        255, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0], 100 if r.valid else 0,
    )  # fmt: skip


def vibration(s: VehicleSnapshot) -> Message:
    """VIBRATION: accel vibration metric and clip count."""
    return mav.MAVLink_vibration_message(
        _us(s.t_boot_s), *s.vibration_mps2, _int(s.accel_clipping, 0, 2**32 - 1), 0, 0
    )


#: Stream message id -> builder returning the message(s) to send, or None.
BUILDERS: dict[int, Callable[[VehicleSnapshot], Message | list[Message] | None]] = {
    mav.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    mav.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mav.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    mav.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS: estimator_status,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: named_value_floats,
    mav.MAVLINK_MSG_ID_HIGHRES_IMU: highres_imu,
    mav.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    mav.MAVLINK_MSG_ID_OPTICAL_FLOW_RAD: optical_flow_rad,
    mav.MAVLINK_MSG_ID_DISTANCE_SENSOR: distance_sensor,
    mav.MAVLINK_MSG_ID_VIBRATION: vibration,
}
