"""The narrow interface between the MAVLink endpoint and the flight computer.

The endpoint reads one immutable :class:`VehicleSnapshot` per tick and calls
the :class:`Vehicle` methods for commands, mission storage and parameters; it
never reaches into the autopilot. An adapter (``vehicle_sim/flight_vehicle.py``)
maps the closed-loop flight computer onto it; tests use a scripted vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.autopilot.nav_source import ExternalPose
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import CommandResult, HomePosition, LandedState, MissionState
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.nav.health import EstimatorHealth


@dataclass(frozen=True, slots=True)
class GpsRaw:
    """The receiver's latest solution, as GPS_RAW_INT reports it.

    Attributes:
        fix_type: GPS_FIX_TYPE (0 none ... 3 3D).
        lat_deg, lon_deg, alt_amsl_m: position, deg / m.
        eph_m, epv_m: 1-sigma accuracy, m.
        speed_mps: ground speed, m/s.
        course_deg: course over ground, deg from north [0, 360).
        satellites: satellites used.
        speed_acc_mps: speed accuracy 1-sigma, m/s.
    """

    fix_type: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    eph_m: float
    epv_m: float
    speed_mps: float
    course_deg: float
    satellites: int
    speed_acc_mps: float


@dataclass(frozen=True, slots=True)
class RawSensors:
    """Latest raw sensor readings (body FRD).

    Attributes:
        accel_mps2, gyro_rad_s: IMU, m/s^2 and rad/s.
        mag_gauss: magnetometer, gauss.
        pressure_hpa: static pressure, hPa.
        pressure_alt_m: barometric altitude, m.
        temperature_c: IMU temperature, deg C.
        imu_t_s: flight-computer time of the IMU sample (HIGHRES_IMU's own time), s.
    """

    accel_mps2: tuple[float, float, float]
    gyro_rad_s: tuple[float, float, float]
    mag_gauss: tuple[float, float, float]
    pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float
    imu_t_s: float


@dataclass(frozen=True, slots=True)
class FlowRaw:
    """The latest optical-flow integration window (OPTICAL_FLOW_RAD).

    Attributes:
        integration_time_s: window, s.
        integrated_xy_rad: flow about the sensor x/y axes, rad.
        integrated_gyro_xyz_rad: sensor gyro integrals, rad (zeros if none).
        quality: 0-255.
        distance_m: range, m (negative = unknown).
    """

    integration_time_s: float
    integrated_xy_rad: tuple[float, float]
    integrated_gyro_xyz_rad: tuple[float, float, float]
    quality: int
    distance_m: float


@dataclass(frozen=True, slots=True)
class RangeRaw:
    """Downward range finder (DISTANCE_SENSOR).

    Attributes:
        distance_m, min_distance_m, max_distance_m: reading and valid range, m.
        valid: False when out of range.
    """

    distance_m: float
    min_distance_m: float
    max_distance_m: float
    valid: bool


@dataclass(frozen=True, slots=True)
class SensorHealth:
    """Which sensors and functions are present and healthy (-> SYS_STATUS bits).

    Attributes:
        gyro_ok, accel_ok, mag_ok, baro_ok, gps_ok: sensor health.
        flow_present, flow_ok: optical flow fitted / healthy.
        range_present, range_ok: range finder fitted / healthy.
        ahrs_ok: attitude estimate healthy.
        prearm_ok: the arming checks pass.
        battery_ok: battery not in failsafe.
    """

    gyro_ok: bool = True
    accel_ok: bool = True
    mag_ok: bool = True
    baro_ok: bool = True
    gps_ok: bool = True
    flow_present: bool = False
    flow_ok: bool = False
    range_present: bool = False
    range_ok: bool = False
    ahrs_ok: bool = True
    prearm_ok: bool = True
    battery_ok: bool = True


@dataclass(frozen=True, slots=True)
class Battery:
    """Battery state (BATTERY_STATUS / SYS_STATUS).

    Attributes:
        voltage_v: pack voltage, V.
        cells: number of series cells.
        current_a: current, A (negative = unknown).
        consumed_mah: charge used, mAh.
        remaining_pct: 0-100, or -1 unknown.
    """

    voltage_v: float
    cells: int
    current_a: float
    consumed_mah: float
    remaining_pct: int


@dataclass(frozen=True, slots=True)
class VehicleSnapshot:
    """Everything the telemetry streams report at one instant (estimate, not truth).

    Attributes:
        t_boot_s: flight-computer time since boot, s.
        booting: still starting up (HEARTBEAT MAV_STATE_BOOT).
        armed: motors armed.
        mode: current PX4 mode.
        failsafe: a failsafe is active (MAV_STATE_CRITICAL when armed).
        landed_state: MAV_LANDED_STATE.
        roll_rad, pitch_rad, yaw_rad: attitude, body FRD -> NED.
        q_wxyz: the same attitude as a quaternion, scalar first.
        rates_body_rad_s: body angular rate, rad/s.
        lat_deg, lon_deg, alt_amsl_m: estimated position.
        alt_rel_m: altitude above home, m.
        pos_ned_m, vel_ned_mps: local position about the estimator origin / velocity.
        position_valid: the estimate has a usable horizontal position.
        home: home position, None before the first good fix.
        gps: the receiver's latest solution.
        sensors: latest raw readings.
        flow: latest optical-flow window, None without a flow sensor.
        range: latest range reading, None without a range finder.
        health: present/healthy flags.
        estimator: filter health summary (the navigation's own record, ``nav/health.py``).
        battery: battery state.
        throttle_pct: collective thrust 0-100.
        vibration_mps2: accel vibration metric per axis, m/s^2.
        accel_clipping: cumulative accelerometer clip count.
        mission_seq: current mission item.
        mission_state: MISSION_STATE.
        fence_enabled: the geofence is in force (SYS_STATUS GEOFENCE present and enabled).
        fence_breached: the estimate breaches it (SYS_STATUS GEOFENCE not healthy).
        origin_lla: the estimator's local origin (lat deg, lon deg, alt m AMSL), the
            point ``pos_ned_m`` is about (GPS_GLOBAL_ORIGIN); None before it has one.
    """

    t_boot_s: float
    booting: bool
    armed: bool
    mode: Px4Mode
    failsafe: bool
    landed_state: LandedState
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    q_wxyz: tuple[float, float, float, float]
    rates_body_rad_s: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    pos_ned_m: tuple[float, float, float]
    vel_ned_mps: tuple[float, float, float]
    position_valid: bool
    home: HomePosition | None
    gps: GpsRaw
    sensors: RawSensors
    flow: FlowRaw | None
    range: RangeRaw | None
    health: SensorHealth
    estimator: EstimatorHealth
    battery: Battery
    throttle_pct: float
    vibration_mps2: tuple[float, float, float]
    accel_clipping: int
    mission_seq: int
    mission_state: MissionState
    fence_enabled: bool = False
    fence_breached: bool = False
    origin_lla: tuple[float, float, float] | None = None


@dataclass(frozen=True, slots=True)
class ItemReached:
    """Event: a mission NAV item was reached."""

    seq: int


@dataclass(frozen=True, slots=True)
class StatusMessage:
    """Event: text for the operator (mode change, warning, mission event).

    Attributes:
        severity: MAV_SEVERITY (0 emergency ... 6 info, 7 debug).
        text: message, any length (split into STATUSTEXT chunks).
    """

    severity: int
    text: str


VehicleEvent = ItemReached | StatusMessage


class Vehicle(Protocol):
    """What the MAVLink endpoint needs from the flight computer."""

    def snapshot(self) -> VehicleSnapshot:
        """The current state, for telemetry."""
        ...

    def drain_events(self) -> list[VehicleEvent]:
        """Events since the last call, oldest first."""
        ...

    def arm(self, force: bool) -> CommandResult:
        """Arm (``force`` skips the checks)."""
        ...

    def disarm(self, force: bool) -> CommandResult:
        """Disarm (refused in the air unless ``force``)."""
        ...

    def takeoff(self, alt_rel_m: float | None) -> CommandResult:
        """Climb to ``alt_rel_m`` above home (None: the MIS_TAKEOFF_ALT parameter) and hold."""
        ...

    def set_mode(self, mode: Px4Mode) -> CommandResult:
        """Switch flight mode (AUTO_LAND land, AUTO_RTL return, AUTO_LOITER hold, ...)."""
        ...

    def start_mission(self, first_seq: int | None) -> CommandResult:
        """Arm if needed and fly the mission from ``first_seq`` (None: the current item)."""
        ...

    def goto(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """Hold at a new position (DO_REPOSITION)."""
        ...

    def set_mission_current(self, seq: int) -> CommandResult:
        """Make ``seq`` the current mission item."""
        ...

    def mission(self) -> tuple[MissionItem, ...]:
        """The stored mission."""
        ...

    def replace_mission(self, items: tuple[MissionItem, ...]) -> CommandResult:
        """Store a complete, validated upload (empty = clear); refusal keeps the old one."""
        ...

    def plan_items(self, mission_type: int) -> tuple[MissionItem, ...]:
        """The stored geofence (MAV_MISSION_TYPE_FENCE) or rally points (RALLY)."""
        ...

    def replace_plan_items(self, mission_type: int, items: tuple[MissionItem, ...]) -> CommandResult:
        """Store a complete, validated fence or rally upload (empty = clear); refusal keeps the old one."""
        ...

    @property
    def params(self) -> ParamStore:
        """The live parameter table (the PARAM service reads and sets it)."""
        ...

    def set_gcs_silence(self, silence_s: float | None) -> None:
        """Wall seconds since the last ground-station heartbeat (None: none seen yet)."""
        ...

    def on_odometry(self, pose: ExternalPose, wall_s: float) -> None:
        """A companion's pose (ODOMETRY) that arrived at wall time ``wall_s``; ignored unless flying on it."""
        ...
