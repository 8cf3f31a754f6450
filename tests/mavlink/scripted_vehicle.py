"""A scripted kinematic vehicle behind the endpoint's `Vehicle` interface, for the tests.

It flies a point mass straight at its target at a fixed speed, executes a
mission (NAV items reached inside their acceptance radius, others skipped),
lands and auto-disarms, and refuses what PX4 refuses. Tests step it with
``step(dt_s)`` and flip ``prearm_ok`` / ``health`` to inject faults.
"""

from __future__ import annotations

import math
from dataclasses import replace

from vehicle_sim.autopilot.geofence import check_fence, check_rally
from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import (
    ACCEPTED,
    CommandResult,
    HomePosition,
    LandedState,
    MavResult,
    MissionState,
)
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.vehicle import (
    Battery,
    GpsRaw,
    ItemReached,
    RawSensors,
    SensorHealth,
    StatusMessage,
    VehicleEvent,
    VehicleSnapshot,
)
from vehicle_sim.nav.health import EstimatorHealth, SourceHealth

HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 32.06, 118.79, 20.0
_M_PER_DEG_LAT = 111_320.0
_FLOWN_MODES = {Px4Mode.AUTO_LOITER, Px4Mode.AUTO_TAKEOFF, Px4Mode.AUTO_MISSION,
                Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND}  # fmt: skip


def _m_per_deg_lon() -> float:
    return _M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT_DEG))


def geodetic_to_ned(lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
    """Flat-earth NED about home, m."""
    return (
        (lat_deg - HOME_LAT_DEG) * _M_PER_DEG_LAT,
        (lon_deg - HOME_LON_DEG) * _m_per_deg_lon(),
        HOME_ALT_M - alt_amsl_m,
    )


def ned_to_geodetic(n: float, e: float, d: float) -> tuple[float, float, float]:
    """Inverse of :func:`geodetic_to_ned`."""
    return HOME_LAT_DEG + n / _M_PER_DEG_LAT, HOME_LON_DEG + e / _m_per_deg_lon(), HOME_ALT_M - d


class ScriptedVehicle:
    """Point-mass vehicle implementing `vehicle_sim.mavlink.vehicle.Vehicle`."""

    step_s = 0.01

    def __init__(self, speed_mps: float = 5.0) -> None:
        self.speed_mps = speed_mps
        self.params = ParamStore()
        self.t_s = 0.0
        self.armed = False
        self.mode = Px4Mode.AUTO_LOITER
        self.pos = [0.0, 0.0, 0.0]
        self.target: tuple[float, float, float] | None = None
        self.items: tuple[MissionItem, ...] = ()
        self.fence_rally: dict[int, tuple[MissionItem, ...]] = {}  # mission_type -> items
        self.mission_seq = 0
        self.mission_state = MissionState.NO_MISSION
        self.prearm_ok = True
        self.health = SensorHealth()
        self.gcs_silence_s: float | None = None
        self.events: list[VehicleEvent] = []
        self.home = HomePosition(HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M, (0.0, 0.0, 0.0))
        self.reached: list[int] = []
        self.poses: list = []  # (wall_s, ExternalPose) of each ODOMETRY taken

    # ----- Vehicle interface ----------------------------------------------

    def snapshot(self) -> VehicleSnapshot:
        lat, lon, alt = ned_to_geodetic(*self.pos)
        on_ground = self.pos[2] >= -0.05
        if on_ground and not (self.armed and self.mode is Px4Mode.AUTO_TAKEOFF):
            landed = LandedState.ON_GROUND
        elif self.mode is Px4Mode.AUTO_LAND:
            landed = LandedState.LANDING
        elif self.mode is Px4Mode.AUTO_TAKEOFF:
            landed = LandedState.TAKEOFF
        else:
            landed = LandedState.IN_AIR
        return VehicleSnapshot(
            t_boot_s=self.t_s, booting=False, armed=self.armed, mode=self.mode, failsafe=False,
            landed_state=landed, roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0,
            q_wxyz=(1.0, 0.0, 0.0, 0.0), rates_body_rad_s=(0.0, 0.0, 0.0),
            lat_deg=lat, lon_deg=lon, alt_amsl_m=alt, alt_rel_m=-self.pos[2],
            pos_ned_m=tuple(self.pos), vel_ned_mps=(0.0, 0.0, 0.0), position_valid=True,
            home=self.home,
            gps=GpsRaw(3, lat, lon, alt, 0.8, 1.2, 0.0, 0.0, 12, 0.2),
            sensors=RawSensors((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4),
                               1013.0, alt, 25.0, self.t_s),
            flow=None, range=None, health=replace(self.health, prearm_ok=self.prearm_ok),
            estimator=EstimatorHealth(self.t_s, 831, 0.1, 0.2, 0.1, 0.1, 0.0, 0.0, 0.5, 0.8, 0, 0, 0,
                                      {"gps_p": SourceHealth(0.2, 0.3, 0.5)}),
            battery=Battery(16.0, 4, 10.0, 100.0, 80), throttle_pct=50.0 if self.armed else 0.0,
            vibration_mps2=(0.1, 0.1, 0.1), accel_clipping=0,
            mission_seq=self.mission_seq, mission_state=self.mission_state,
        )  # fmt: skip

    def drain_events(self) -> list[VehicleEvent]:
        out, self.events = self.events, []
        return out

    def arm(self, force: bool) -> CommandResult:
        if not (self.prearm_ok or force):
            return CommandResult(MavResult.TEMPORARILY_REJECTED, "Arming denied: preflight checks failing")
        self.armed = True
        return ACCEPTED

    def disarm(self, force: bool) -> CommandResult:
        if self.pos[2] < -0.05 and not force:
            return CommandResult(MavResult.TEMPORARILY_REJECTED, "Disarming denied: not landed")
        self.armed = False
        return ACCEPTED

    def takeoff(self, alt_rel_m: float | None) -> CommandResult:
        if not self.armed:
            return CommandResult(MavResult.TEMPORARILY_REJECTED, "Takeoff denied: not armed")
        alt = self.params["MIS_TAKEOFF_ALT"] if alt_rel_m is None else alt_rel_m
        self._set_mode(Px4Mode.AUTO_TAKEOFF)
        self.target = (self.pos[0], self.pos[1], -alt)
        return ACCEPTED

    def set_mode(self, mode: Px4Mode) -> CommandResult:
        if mode not in _FLOWN_MODES:
            return CommandResult(MavResult.TEMPORARILY_REJECTED, f"{mode.name} denied: mode not available")
        if mode is Px4Mode.AUTO_MISSION:
            if not self.items:
                return CommandResult(MavResult.TEMPORARILY_REJECTED, "Mission mode denied: no mission")
            self.mission_state = MissionState.ACTIVE
        elif self.mission_state is MissionState.ACTIVE:
            self.mission_state = MissionState.PAUSED
        self._set_mode(mode)
        if mode is Px4Mode.AUTO_LOITER:
            self.target = tuple(self.pos)
        elif mode is Px4Mode.AUTO_RTL:
            self.target = (0.0, 0.0, self.pos[2])
        elif mode is Px4Mode.AUTO_LAND:
            self.target = (self.pos[0], self.pos[1], 0.0)
        return ACCEPTED

    def start_mission(self, first_seq: int | None) -> CommandResult:
        if first_seq is not None:
            self.mission_seq = first_seq
        if not self.armed:
            result = self.arm(False)
            if not result.accepted:
                return result
        return self.set_mode(Px4Mode.AUTO_MISSION)

    def goto(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        self._set_mode(Px4Mode.AUTO_LOITER)
        self.target = geodetic_to_ned(lat_deg, lon_deg, alt_amsl_m)
        return ACCEPTED

    def set_mission_current(self, seq: int) -> CommandResult:
        self.mission_seq = seq
        return ACCEPTED

    def mission(self) -> tuple[MissionItem, ...]:
        return self.items

    def replace_mission(self, items: tuple[MissionItem, ...]) -> CommandResult:
        self.items = items
        self.mission_seq = next((i.seq for i in items if i.current), 0)
        self.mission_state = MissionState.NOT_STARTED if items else MissionState.NO_MISSION
        return ACCEPTED

    def plan_items(self, mission_type: int) -> tuple[MissionItem, ...]:
        return self.fence_rally.get(mission_type, ())

    def replace_plan_items(self, mission_type: int, items: tuple[MissionItem, ...]) -> CommandResult:
        problem = (check_fence if mission_type == 1 else check_rally)(items)
        if problem is not None:
            return CommandResult(MavResult.DENIED, f"{problem.result.name}: {problem.reason}")
        self.fence_rally[mission_type] = items
        return ACCEPTED

    def on_odometry(self, pose, wall_s: float) -> None:
        self.poses.append((wall_s, pose))

    def set_gcs_silence(self, silence_s: float | None) -> None:
        self.gcs_silence_s = silence_s

    # ----- simulation -----------------------------------------------------

    def _set_mode(self, mode: Px4Mode) -> None:
        if mode is not self.mode:
            self.mode = mode
            self.events.append(StatusMessage(6, f"Mode {mode.name}"))

    def _item_target(self, item: MissionItem) -> tuple[float, float, float] | None:
        if item.command not in (16, 19, 21, 22):
            return None
        alt = item.z + (HOME_ALT_M if item.frame in (3, 6) else 0.0)
        if item.command == 21:
            alt = HOME_ALT_M
        if item.command == 22 and item.x == 0 and item.y == 0:
            return (self.pos[0], self.pos[1], HOME_ALT_M - alt)
        return geodetic_to_ned(item.x * 1e-7, item.y * 1e-7, alt)

    def step(self, dt_s: float | None = None) -> None:
        """Advance the kinematics and the mission by ``dt_s`` seconds (default ``step_s``)."""
        dt_s = self.step_s if dt_s is None else dt_s
        self.t_s += dt_s
        if not self.armed:
            return
        if self.mode is Px4Mode.AUTO_MISSION and self.mission_state is MissionState.ACTIVE:
            self._step_mission()
        if self.target is not None:
            delta = [t - p for t, p in zip(self.target, self.pos)]
            dist = math.sqrt(sum(d * d for d in delta))
            move = min(dist, self.speed_mps * dt_s)
            if dist > 1e-9:
                self.pos = [p + d / dist * move for p, d in zip(self.pos, delta)]
        if self.mode is Px4Mode.AUTO_TAKEOFF and self.target and abs(self.pos[2] - self.target[2]) < 0.1:
            self.set_mode(Px4Mode.AUTO_LOITER)
        if self.mode is Px4Mode.AUTO_RTL and math.hypot(self.pos[0], self.pos[1]) < 0.1:
            self.set_mode(Px4Mode.AUTO_LAND)
        if self.mode is Px4Mode.AUTO_LAND and self.pos[2] >= -0.01:
            self.armed = False
            self.events.append(StatusMessage(6, "Landed, disarmed"))

    def _step_mission(self) -> None:
        while self.mission_seq < len(self.items):
            item = self.items[self.mission_seq]
            target = self._item_target(item)
            if target is None:
                self.mission_seq += 1
                continue
            self.target = target
            radius = item.param2 if item.command == 16 and item.param2 > 0 else 3.0
            dist = math.dist(target, self.pos)
            if dist > radius and not (item.command == 21 and self.pos[2] >= -0.01):
                return
            self.events.append(ItemReached(item.seq))
            self.reached.append(item.seq)
            if self.mission_seq + 1 >= len(self.items):
                self.mission_state = MissionState.COMPLETE
                return
            self.mission_seq += 1
