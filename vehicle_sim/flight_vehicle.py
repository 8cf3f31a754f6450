"""The closed-loop simulation behind the MAVLink endpoint's `Vehicle` interface.

It lives beside `simulate` and `run`, not in `mavlink/`: it composes the simulation
runner and the endpoint, and the MAVLink package imports neither the runner nor
the world.

`FlightVehicle` wraps a `vehicle_sim.simulate.Simulation`: commands go to its
autopilot, snapshots are built from what the flight computer knows (the
navigation solution, the last sensor samples, the autopilot status) and never
from the world's truth. Snapshots are rebuilt at most every
:data:`SNAPSHOT_PERIOD_S` of wall clock (and at once after a command), the
estimator summary every :data:`ESTIMATOR_PERIOD_S`, so a fast simulation does
not spend its time formatting telemetry. The raw sensors are the exception:
a snapshot always carries the newest IMU sample with its own time, so a
HIGHRES_IMU stream faster than the cache sends a fresh sample each time, as
PX4 does, never one sample under several times.

Home: the autopilot sets home at arming; before that HOME_POSITION reports the
estimated position at the first good fix (PX4 does the same), so clients see
"home ok" while still on the ground.

Navigation source: with ``nav="external"`` the flight computer flies on a
companion's ODOMETRY through a `NavSelector`, whose wall-clock timeout this
adapter runs before each step and whose switches it says as STATUSTEXT.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.autopilot.nav_source import ExternalPose, NavSelector
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import (
    ACCEPTED,
    AutopilotStatus,
    CommandResult,
    EventKind,
    FlightMode,
    HomePosition,
    MavResult,
)
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.vehicle import (
    Battery,
    FlowRaw,
    GpsRaw,
    ItemReached,
    RangeRaw,
    RawSensors,
    SensorHealth,
    StatusMessage,
    VehicleEvent,
    VehicleSnapshot,
)
from vehicle_sim.mavlink.wire import mav
from vehicle_sim.nav import health
from vehicle_sim.quat import quat_to_euler
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, MagSample, RangeSample
from vehicle_sim.simulate import TICK_S, Simulation

#: ``--nav``: what guidance and control fly on.
NAV_SOURCES = ("internal", "external")
SNAPSHOT_PERIOD_S = 0.02
ESTIMATOR_PERIOD_S = 0.2
#: A sensor is healthy while its last sample is younger than this, s.
SENSOR_TIMEOUT_S = 1.0
#: Accelerometer range; a sample at or beyond it counts as clipped, m/s^2 (16 g).
ACCEL_RANGE_MPS2 = 16 * 9.80665
#: Time constant of the vibration metric, s.
VIBRATION_TAU_S = 1.0


def _vec(a: np.ndarray | None, n: int) -> tuple[float, ...]:
    return tuple(float(v) for v in a) if a is not None else (0.0,) * n


class FlightVehicle:
    """Adapts a `Simulation` to `vehicle_sim.mavlink.vehicle.Vehicle` (+ stepping).

    Args:
        sim: the closed loop, already built.
        wall_clock: monotonic clock for the snapshot cache, the autopilot's
            auto-disarm timers (a pilot's reaction time does not scale with ``--speed``)
            and the companion's ODOMETRY timeout, s.
        nav: ``internal`` flies on the own estimator; ``external`` on a companion's
            ODOMETRY while it is fresh (`vehicle_sim.autopilot.nav_source`).
    """

    step_s = TICK_S

    def __init__(self, sim: Simulation, wall_clock: Callable[[], float] = time.monotonic,
                 nav: str = "internal") -> None:  # fmt: skip
        if nav not in NAV_SOURCES:
            raise ValueError(f"nav must be one of {', '.join(NAV_SOURCES)}, got {nav!r}")
        self.sim = sim
        self._clock = wall_clock
        self.nav_selector: NavSelector | None = None
        if nav == "external":
            self.nav_selector = NavSelector(sim.fc.estimator)
            sim.fc.nav_source = self.nav_selector
        self._said: list[VehicleEvent] = []
        sim.autopilot.set_wall_clock(wall_clock)
        self._last: dict[type, object] = {}
        # HIGHRES_IMU, flow and range need the latest of each; the board keeps only IMU and GPS.
        sim.fc.add_sample_listener(self._remember)
        self._event_cursor = sim.autopilot.event_count
        self._snap: VehicleSnapshot | None = None
        self._t_snap_wall = -math.inf
        self._estimator: health.EstimatorHealth | None = None
        self._t_est_wall = -math.inf
        self._origin_key: tuple[float, float, float] | None = None
        self._origin: geodesy.Home | None = None
        self._first_fix_home: HomePosition | None = None
        self._consumed_mah = 0.0
        self._t_consumed_s = 0.0
        self._accel_mean = np.zeros(3)
        self._accel_var = np.zeros(3)
        self._clipping = 0
        self._t_imu_s = -1.0

    def _remember(self, sample: object) -> None:
        self._last[type(sample)] = sample

    # ----- stepping -------------------------------------------------------

    @property
    def t_s(self) -> float:
        """Simulation time, s."""
        return self.sim.t_s

    def step(self) -> None:
        """One closed-loop tick (4 ms), plus the vibration bookkeeping and the navigation source's timeout."""
        selector = self.nav_selector
        if selector is not None:
            said = selector.update(self._clock())
            if said is not None:
                severity = mav.MAV_SEVERITY_NOTICE if selector.external else mav.MAV_SEVERITY_WARNING
                self._said.append(StatusMessage(severity, said))
        self.sim.step()
        imu = self.sim.fc.last_imu
        if imu is None or imu.t_s == self._t_imu_s:
            return
        self._t_imu_s = imu.t_s
        a = np.asarray(imu.accel_mps2, float)
        alpha = min(1.0, imu.dt_s / VIBRATION_TAU_S)
        self._accel_mean += alpha * (a - self._accel_mean)
        self._accel_var += alpha * ((a - self._accel_mean) ** 2 - self._accel_var)
        self._clipping += int(np.any(np.abs(a) >= ACCEL_RANGE_MPS2))

    # ----- Vehicle interface: state ---------------------------------------

    def snapshot(self) -> VehicleSnapshot:
        """The current state (cached for :data:`SNAPSHOT_PERIOD_S` of wall clock)."""
        now = self._clock()
        if self._snap is None or now - self._t_snap_wall >= SNAPSHOT_PERIOD_S:
            self._snap = self._build(now)
            self._t_snap_wall = now
        elif (imu := self.sim.fc.last_imu) is not None and imu.t_s != self._snap.sensors.imu_t_s:
            self._snap = replace(self._snap, sensors=self._raw_sensors())
        return self._snap

    def _invalidate(self) -> None:
        self._snap = None

    def _origin_home(self, lat: float | None, lon: float | None, alt: float | None) -> geodesy.Home | None:
        if lat is None or lon is None or alt is None:
            return None
        key = (lat, lon, alt)
        if key != self._origin_key:
            self._origin_key, self._origin = key, geodesy.Home(lat, lon, alt)
        return self._origin

    def _estimator_health(self, now: float) -> health.EstimatorHealth:
        if self._estimator is None or now - self._t_est_wall >= ESTIMATOR_PERIOD_S:
            self._t_est_wall = now
            status = getattr(self.sim.fc.estimator, "status", None)
            nav = self.sim.fc.nav
            if status is None:
                self._estimator = health.without_filter(self.sim.fc.t_s, nav.pos_horiz_accuracy_m, nav.pos_vert_accuracy_m)
            else:
                self._estimator = status()
        return self._estimator

    def _raw_sensors(self) -> RawSensors:
        imu = self.sim.fc.last_imu
        mag: MagSample | None = self._last.get(MagSample)  # type: ignore[assignment]
        baro: BaroSample | None = self._last.get(BaroSample)  # type: ignore[assignment]
        return RawSensors(
            _vec(imu.accel_mps2 if imu else None, 3),  # type: ignore[arg-type]
            _vec(imu.gyro_rad_s if imu else None, 3),  # type: ignore[arg-type]
            _vec(mag.field_body_gauss if mag else None, 3),  # type: ignore[arg-type]
            baro.pressure_pa / 100.0 if baro else 0.0,
            baro.alt_m if baro else 0.0,
            imu.temperature_c if imu else 25.0,
            imu.t_s if imu else 0.0,
        )

    def _fresh(self, kind: type, t_s: float) -> bool:
        sample = self._last.get(kind)
        return sample is not None and t_s - sample.t_s < SENSOR_TIMEOUT_S  # type: ignore[attr-defined]

    def _build(self, now: float) -> VehicleSnapshot:
        fc = self.sim.fc
        status: AutopilotStatus = fc.autopilot.status()
        nav = fc.nav
        t = fc.t_s
        origin = self._origin_home(nav.origin_lat_deg, nav.origin_lon_deg, nav.origin_alt_m)
        position_ok = origin is not None and nav.pos_horiz_valid and nav.pos_vert_valid
        pos = np.asarray(nav.pos_ned_m, float)
        if origin is not None:
            lat, lon, alt = geodesy.ned_to_geodetic(pos, origin)
        else:
            lat = lon = alt = math.nan
        gps_sample: GpsSample | None = fc.last_gps
        gps_ok = gps_sample is not None and gps_sample.fix_type >= 3 and t - gps_sample.t_s < SENSOR_TIMEOUT_S
        home = self._home(status, position_ok and gps_ok, lat, lon, alt, pos)
        alt_rel = (home.pos_ned_m[2] - float(pos[2])) if home is not None else -float(pos[2])
        roll, pitch, yaw = quat_to_euler(nav.q_wxyz)
        imu = fc.last_imu
        gyro = (imu.gyro_rad_s - nav.gyro_bias_rad_s) if imu is not None else None
        flow: FlowSample | None = self._last.get(FlowSample)  # type: ignore[assignment]
        rng: RangeSample | None = self._last.get(RangeSample)  # type: ignore[assignment]
        battery = status.battery
        if battery is not None and math.isfinite(battery.current_a) and t > self._t_consumed_s:
            self._consumed_mah += battery.current_a * (t - self._t_consumed_s) / 3.6
        self._t_consumed_s = t
        return VehicleSnapshot(
            t_boot_s=t,
            booting=False,
            armed=status.armed,
            mode=Px4Mode(status.mode.value),
            failsafe=bool(status.failsafe),
            landed_state=status.landed_state,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
            q_wxyz=_vec(nav.q_wxyz, 4),  # type: ignore[arg-type]
            rates_body_rad_s=_vec(gyro, 3),  # type: ignore[arg-type]
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            alt_rel_m=alt_rel,
            pos_ned_m=_vec(pos, 3),  # type: ignore[arg-type]
            vel_ned_mps=_vec(nav.vel_ned_mps, 3),  # type: ignore[arg-type]
            position_valid=position_ok,
            home=home,
            gps=self._gps(gps_sample),
            sensors=self._raw_sensors(),
            flow=None if flow is None else FlowRaw(
                flow.integration_time_s, _vec(flow.integrated_flow_rad, 2),  # type: ignore[arg-type]
                _vec(flow.integrated_gyro_rad, 3), flow.quality, flow.distance_m,  # type: ignore[arg-type]
            ),
            range=None if rng is None else RangeRaw(
                rng.distance_m, rng.min_distance_m, rng.max_distance_m, rng.valid
            ),
            health=SensorHealth(
                gyro_ok=imu is not None and t - imu.t_s < SENSOR_TIMEOUT_S,
                accel_ok=imu is not None and t - imu.t_s < SENSOR_TIMEOUT_S,
                mag_ok=self._fresh(MagSample, t),
                baro_ok=self._fresh(BaroSample, t),
                gps_ok=gps_ok,
                flow_present=flow is not None,
                # Quality 0 (out of range, e.g. on the ground) is not a sensor fault.
                flow_ok=self._fresh(FlowSample, t),
                range_present=rng is not None,
                range_ok=self._fresh(RangeSample, t) and rng is not None and rng.valid,
                ahrs_ok=nav.attitude_valid,
                prearm_ok=status.arm_ready,
                battery_ok=battery is None or battery.remaining > fc.params["BAT_CRIT_THR"],
            ),
            estimator=self._estimator_health(now),
            battery=Battery(
                battery.voltage_v if battery else math.nan,
                int(fc.params["BAT1_N_CELLS"]),
                battery.current_a if battery else -1.0,
                self._consumed_mah,
                int(round(100 * battery.remaining)) if battery else -1,
            ),
            throttle_pct=50.0 * fc.controller.thrust_fraction_of_hover if status.armed else 0.0,
            vibration_mps2=tuple(float(v) for v in np.sqrt(np.maximum(self._accel_var, 0.0))),  # type: ignore[arg-type]
            accel_clipping=self._clipping,
            mission_seq=status.mission_seq,
            mission_state=status.mission_state,
            fence_enabled=status.fence_enabled,
            fence_breached=bool(status.fence_breach),
            origin_lla=None if origin is None else (origin.lat_deg, origin.lon_deg, origin.alt_amsl_m),
        )

    def _home(self, status: AutopilotStatus, fix_ok: bool, lat: float, lon: float, alt: float,
              pos: np.ndarray) -> HomePosition | None:  # fmt: skip
        h = status.home
        if h is not None and math.isfinite(h.lat_deg):
            return h
        if self._first_fix_home is None and fix_ok:
            self._first_fix_home = HomePosition(lat, lon, alt, _vec(pos, 3))  # type: ignore[arg-type]
        return self._first_fix_home

    @staticmethod
    def _gps(s: GpsSample | None) -> GpsRaw:
        if s is None:
            return GpsRaw(0, 0.0, 0.0, 0.0, math.nan, math.nan, 0.0, 0.0, 0, math.nan)
        vn, ve = float(s.vel_ned_mps[0]), float(s.vel_ned_mps[1])
        course = math.degrees(math.atan2(ve, vn)) % 360.0
        return GpsRaw(s.fix_type, s.lat_deg, s.lon_deg, s.alt_amsl_m, s.eph_m, s.epv_m,
                      math.hypot(vn, ve), course, s.satellites, s.sacc_mps)  # fmt: skip

    def drain_events(self) -> list[VehicleEvent]:
        """Autopilot events since the last call (ITEM_REACHED also as MISSION_ITEM_REACHED)."""
        ap = self.sim.autopilot
        events = ap.events_since(self._event_cursor)
        self._event_cursor += len(events)
        out, self._said = self._said, []
        if out:
            self._invalidate()
        for ev in events:
            if ev.kind is EventKind.ITEM_REACHED and ev.seq >= 0:
                out.append(ItemReached(ev.seq))
            if ev.kind is not EventKind.COMMAND_REFUSED:  # the command's answer says it, once
                out.append(StatusMessage(int(ev.severity), ev.text))
        if events:
            self._invalidate()
        return out

    # ----- Vehicle interface: commands --------------------------------------

    def _do(self, result: CommandResult) -> CommandResult:
        self._invalidate()
        return result

    def arm(self, force: bool) -> CommandResult:
        """Arm through the autopilot's checks (``force`` skips them)."""
        return self._do(self.sim.autopilot.arm(force))

    def disarm(self, force: bool) -> CommandResult:
        """Disarm (refused in the air unless forced)."""
        return self._do(self.sim.autopilot.disarm(force))

    def takeoff(self, alt_rel_m: float | None) -> CommandResult:
        """AUTO.TAKEOFF to ``alt_rel_m`` above home (None: MIS_TAKEOFF_ALT)."""
        return self._do(self.sim.autopilot.takeoff(alt_rel_m))

    def set_mode(self, mode: Px4Mode) -> CommandResult:
        """Switch to a PX4 mode the autopilot flies (HOLD, TAKEOFF, MISSION, RTL, LAND)."""
        flight_mode = FlightMode.from_px4(mode.main, mode.sub)
        if flight_mode is None:
            return CommandResult(MavResult.TEMPORARILY_REJECTED, f"{mode.name} denied: mode not available")
        return self._do(self.sim.autopilot.set_mode(flight_mode))

    def start_mission(self, first_seq: int | None) -> CommandResult:
        """Arm if needed and fly the mission from ``first_seq`` (None: current)."""
        return self._do(self.sim.autopilot.start_mission(first_seq))

    def goto(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """Hold at a new position."""
        return self._do(self.sim.autopilot.goto(lat_deg, lon_deg, alt_amsl_m))

    def set_mission_current(self, seq: int) -> CommandResult:
        """Make ``seq`` the current item (mode unchanged)."""
        return self._do(self.sim.autopilot.set_current(seq))

    def mission(self) -> tuple[MissionItem, ...]:
        """The stored mission."""
        return tuple(self.sim.autopilot.mission.items)

    def replace_mission(self, items: tuple[MissionItem, ...]) -> CommandResult:
        """Store a complete upload (empty: clear); a refusal keeps the old mission."""
        ap = self.sim.autopilot
        if not items:
            ap.clear_mission()
            return self._do(ACCEPTED)
        result, reason = ap.set_mission(items)
        if reason:
            return CommandResult(MavResult.DENIED, f"{result.name}: {reason}")
        return self._do(ACCEPTED)

    def plan_items(self, mission_type: int) -> tuple[MissionItem, ...]:
        """The stored geofence (MAV_MISSION_TYPE_FENCE) or rally points (RALLY)."""
        ap = self.sim.autopilot
        return ap.fence_items if mission_type == mav.MAV_MISSION_TYPE_FENCE else ap.rally_items

    def replace_plan_items(self, mission_type: int, items: tuple[MissionItem, ...]) -> CommandResult:
        """Store a complete fence or rally upload (empty: clear); a refusal keeps the old one."""
        ap = self.sim.autopilot
        store = ap.set_fence if mission_type == mav.MAV_MISSION_TYPE_FENCE else ap.set_rally
        result, reason = store(items)
        if reason:
            return CommandResult(MavResult.DENIED, f"{result.name}: {reason}")
        return self._do(ACCEPTED)

    @property
    def params(self) -> ParamStore:
        """The flight computer's live parameter table."""
        return self.sim.fc.params

    def on_odometry(self, pose: ExternalPose, wall_s: float) -> None:
        """A companion's pose, to fly on with ``nav="external"`` (ignored otherwise)."""
        if self.nav_selector is not None:
            self.nav_selector.on_pose(pose, wall_s)

    def set_gcs_silence(self, silence_s: float | None) -> None:
        """Feed the link-loss failsafe (wall seconds since the last GCS heartbeat)."""
        self.sim.autopilot.set_gcs_silence(silence_s)
