"""The autopilot: arming, flight modes with PX4 semantics, mission, failsafes, land detection.

`Autopilot.update` runs at 10 Hz on the navigation solution (never truth) and
returns the `Goal` guidance flies. Command methods act at the time of the last
update and return a `CommandResult`; everything that happens is appended to an
event log (`events_since`). See the package docstring for the whole API.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.autopilot.executor import Handover, MissionExecutor
from vehicle_sim.autopilot.geofence import GfAction, Geofence, check_fence, check_rally
from vehicle_sim.autopilot.mission import (
    RELATIVE_ALT_FRAMES,
    MavCmd,
    MissionItem,
    MissionResult,
    check_mission,
)
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import (
    ACCEPTED,
    AutopilotStatus,
    BatteryState,
    CommandResult,
    Event,
    EventKind,
    FlightMode,
    HomePosition,
    LandedState,
    MavResult,
    MissionState,
    Severity,
)
from vehicle_sim.control.guidance import Goal, GoalKind
from vehicle_sim.nav.solution import NavSolution

Vec3 = tuple[float, float, float]

#: Collective below this fraction of hover thrust, with no motion, means "on the ground".
LAND_THRUST_FRACTION = 0.85
LAND_VERT_SPEED_MPS = 0.25
LAND_HORIZ_SPEED_MPS = 0.5
LAND_DETECT_TIME_S = 1.0
#: While landing: less height change than this over LAND_STALL_TIME_S also means touchdown
#: (covers an estimate whose vertical velocity is stuck when only the baro is left).
LAND_STALL_M = 0.2
LAND_STALL_TIME_S = 2.0
#: A takeoff or RTL climb counts as done within this of its altitude, m.
CLIMB_DONE_M = 0.5
#: RTL starts its descent within this horizontal distance of home, m.
RTL_HOME_RADIUS_M = 1.0


@dataclass(frozen=True, slots=True)
class AutopilotInputs:
    """What the flight computer feeds the autopilot each tick.

    Attributes:
        t_s: flight-computer time, s.
        nav: the navigation solution.
        estimator_ok: the estimator reports no fault (its own health verdict).
        gps_fix_type: fix type of the last GPS sample (0 when none yet).
        t_last_gps_fix_s: arrival time of the last GPS sample with a 3D fix, -inf if none.
        thrust_fraction_of_hover: last collective / (m g), for the land detector.
        battery: the last battery reading, None without one.
    """

    t_s: float
    nav: NavSolution
    estimator_ok: bool
    gps_fix_type: int
    t_last_gps_fix_s: float
    thrust_fraction_of_hover: float
    battery: BatteryState | None = None


class Autopilot:
    """Commander and navigator of the flight computer.

    Args:
        params: the live parameter table (read every tick, so changes apply at once).
    """

    def __init__(self, params: ParamStore) -> None:
        self.params = params
        self.mode = FlightMode.HOLD
        self.armed = False
        self.landed_state = LandedState.ON_GROUND
        self.home: HomePosition | None = None
        self.mission = MissionExecutor()
        self.goal = Goal(GoalKind.IDLE)
        self._events: list[Event] = []
        self._t_s = 0.0
        self._inp: AutopilotInputs | None = None
        self._in_air = False
        self._climb: Goal | None = None  # takeoff / mission-start climb in progress
        self._rtl_phase = ""
        self._t_rtl_phase_s = 0.0
        self._t_maybe_landed_s: float | None = None
        self._land_heights: deque[tuple[float, float]] = deque()
        self._t_landed_person_s = 0.0
        self._t_armed_person_s = 0.0
        self._took_off = False
        self._gps_lost_since: float | None = None
        self._est_bad_since: float | None = None
        self._est_failsafe = False
        self._gcs_heard_s: float | None = None
        self._link_lost = False
        self._battery_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency
        self._battery: BatteryState | None = None
        self._takeoff_alt_rel_m: float | None = None
        self._rtl_alt_d = 0.0
        self._wall_clock: Callable[[], float] | None = None
        self.fence_items: tuple[MissionItem, ...] = ()
        self.rally_items: tuple[MissionItem, ...] = ()
        self._fence: Geofence | None = None  # zones of fence_items about _fence_origin
        self._fence_origin: tuple[float, float, float] | None = None
        self._breach = ""
        self._rtl_dest: Vec3 = (0.0, 0.0, 0.0)

    def set_wall_clock(self, clock: Callable[[], float]) -> None:
        """Time what a person reacts to on ``clock`` (wall seconds), not on simulated time.

        The auto-disarm timers (COM_DISARM_PRFLT after arming, COM_DISARM_LAND
        after landing) give the pilot time to act, so under ``--speed 4`` they
        must not run out four times sooner. The MAVLink layer sets this; a
        bare simulation keeps simulated time.
        """
        self._wall_clock = clock

    def _person_s(self) -> float:
        """Now on the clock of the timers a person reacts to, s."""
        return self._t_s if self._wall_clock is None else self._wall_clock()

    # ------------------------------------------------------------------ events
    def _emit(self, kind: EventKind, severity: Severity, text: str, seq: int = -1) -> None:
        self._events.append(Event(self._t_s, kind, severity, text, seq))

    @property
    def event_count(self) -> int:
        """Number of events so far."""
        return len(self._events)

    def events_since(self, index: int) -> tuple[Event, ...]:
        """Events from position `index` on (keep your own cursor: `event_count`)."""
        return tuple(self._events[index:])

    # ------------------------------------------------------------- geometry
    def _pos(self) -> Vec3:
        p = self._inp.nav.pos_ned_m if self._inp else (0.0, 0.0, 0.0)
        return (float(p[0]), float(p[1]), float(p[2]))

    def _home_ned(self) -> Vec3:
        return self.home.pos_ned_m if self.home else (0.0, 0.0, 0.0)

    def alt_rel_m(self) -> float:
        """Estimated height above home, m."""
        return self._home_ned()[2] - self._pos()[2]

    def item_to_ned(self, item: MissionItem) -> Vec3:
        """A positional mission item in the estimator's NED frame, m (NaN where unknown).

        A NAV_TAKEOFF without altitude (NaN) goes to MIS_TAKEOFF_ALT above home.
        """
        nav = self._inp.nav if self._inp else None
        home_d = self._home_ned()[2]
        if nav is None or nav.origin_lat_deg is None:
            return (math.nan, math.nan, math.nan)
        origin = self._origin()
        if item.command == MavCmd.NAV_TAKEOFF and math.isnan(item.z):
            down = home_d - float(self.params["MIS_TAKEOFF_ALT"])  # NaN: the default, as PX4
        elif item.frame in RELATIVE_ALT_FRAMES:
            down = home_d - item.z
        else:
            down = origin.alt_amsl_m - item.z
        ned = geodesy.geodetic_to_ned(item.lat_deg, item.lon_deg, origin.alt_amsl_m, origin)
        return (float(ned[0]), float(ned[1]), down)

    def _origin(self) -> geodesy.Home:
        nav = self._inp.nav
        return geodesy.Home(nav.origin_lat_deg, nav.origin_lon_deg, nav.origin_alt_m)

    def _xy_valid(self) -> bool:
        return bool(self._inp and self._inp.nav.pos_horiz_valid)

    def _speeds(self) -> dict[str, float]:
        p = self.params
        return {
            "speed_xy_mps": min(float(p["MPC_XY_CRUISE"]), float(p["MPC_XY_VEL_MAX"])),
            "speed_up_mps": float(p["MPC_Z_VEL_MAX_UP"]),
            "speed_down_mps": float(p["MPC_Z_VEL_MAX_DN"]),
        }

    def _fly_to(self, target: Vec3, **kw: float) -> Goal:
        args = self._speeds() | kw
        return Goal(GoalKind.FLY, target_ned_m=target, xy_position_valid=self._xy_valid(), **args)

    def _braking_point(self) -> Vec3:
        """Where the vehicle stops if it brakes now at MPC_ACC_HOR (horizontal only)."""
        n, e, d = self._pos()
        if self._inp is None:
            return (n, e, d)
        v = self._inp.nav.vel_ned_mps
        acc = float(self.params["MPC_ACC_HOR"])
        vn, ve = float(v[0]), float(v[1])
        speed = math.hypot(vn, ve)
        k = speed / (2.0 * acc)
        return (n + vn * k, e + ve * k, d)

    # ----------------------------------------------------------- arming
    def arm_refusal(self) -> str:
        """Why arming would be refused now, or "" when the checks pass."""
        if self._inp is None:
            return "estimator not started"
        nav = self._inp.nav
        if self._in_air:
            return "already flying"
        if not self._inp.estimator_ok:
            return "estimator unhealthy"
        if not nav.attitude_valid:
            return "attitude estimate not valid"
        gps_needed = not int(self.params["COM_ARM_WO_GPS"])
        if gps_needed and self._inp.gps_fix_type < 3:
            return "no GPS 3D fix"
        if gps_needed and nav.origin_lat_deg is None:
            return "no global position (estimator origin not set)"
        if not (nav.velocity_valid and nav.pos_vert_valid):
            return "position estimate not valid"
        if gps_needed and not nav.pos_horiz_valid:
            return "horizontal position estimate not valid"
        if self._battery is not None and self._battery.remaining < float(self.params["BAT_LOW_THR"]):
            return f"battery low ({self._battery.remaining:.0%})"
        if self._breach and int(self.params["GF_ACTION"]) != GfAction.NONE:
            return f"geofence: {self._breach}"
        if self.mode == FlightMode.MISSION and not self.mission.items:
            return "no mission uploaded"
        if self.mode == FlightMode.MISSION and nav.origin_lat_deg is None:
            return "no global position for the mission"
        return ""

    def arm(self, force: bool = False) -> CommandResult:
        """Arm the motors (idempotent). Sets home to the current position.

        Args:
            force: skip the pre-arm checks (MAVLink's 21196 magic).

        Returns:
            ACCEPTED, or TEMPORARILY_REJECTED with the failed check.
        """
        if self.armed:
            return ACCEPTED
        reason = "" if force else self.arm_refusal()
        if reason:
            return self._refuse(f"Arming denied: {reason}")
        if self._inp is None:
            return self._refuse("Arming denied: estimator not started")
        self.armed = True
        self._t_armed_person_s = self._person_s()
        self._took_off = False
        self._set_home()
        self._emit(EventKind.ARMED, Severity.INFO, "Armed")
        if self.mode in (FlightMode.TAKEOFF, FlightMode.MISSION):
            self._enter(self.mode, "")
        else:
            self.goal = Goal(GoalKind.IDLE)
        return ACCEPTED

    def disarm(self, force: bool = False) -> CommandResult:
        """Disarm; refused in the air unless `force`."""
        if not self.armed:
            return ACCEPTED
        if self._in_air and not force:
            return self._refuse("Disarming denied: not landed")
        self._disarm("Disarmed")
        return ACCEPTED

    def _disarm(self, text: str) -> None:
        self.armed = False
        self._in_air = False
        self._climb = None
        self.landed_state = LandedState.ON_GROUND
        self.goal = Goal(GoalKind.IDLE)
        self._emit(EventKind.DISARMED, Severity.INFO, text)

    def _set_home(self) -> None:
        nav = self._inp.nav
        n, e, d = self._pos()
        if nav.origin_lat_deg is not None:
            lat, lon, alt = geodesy.ned_to_geodetic(np.array([n, e, d]), self._origin())
        else:
            lat = lon = alt = math.nan
        self.home = HomePosition(lat, lon, alt, (n, e, d))

    def _refuse(self, reason: str, result: MavResult = MavResult.TEMPORARILY_REJECTED) -> CommandResult:
        self._emit(EventKind.COMMAND_REFUSED, Severity.CRITICAL, reason)
        return CommandResult(result, reason)

    # -------------------------------------------------------------- modes
    def set_mode(self, mode: FlightMode) -> CommandResult:
        """Switch flight mode (PX4 semantics; idempotent).

        HOLD holds here (on the ground: stays landed); TAKEOFF climbs to
        MIS_TAKEOFF_ALT above home and then holds; MISSION flies the stored
        mission from the current item (climbing first when on the ground); RTL
        climbs to RTL_RETURN_ALT, returns and lands; LAND lands here.

        Returns:
            ACCEPTED, or TEMPORARILY_REJECTED with the reason.
        """
        if mode == FlightMode.MISSION and not self.mission.items:
            return self._refuse("Mission mode denied: no mission")
        if mode == FlightMode.MISSION and (self._inp is None or self._inp.nav.origin_lat_deg is None):
            return self._refuse("Mission mode denied: no global position")
        if mode == FlightMode.MISSION and self.mission.state == MissionState.COMPLETE and self._in_air:
            return self._refuse("Mission mode denied: mission complete, set a current item first")
        if mode == self.mode:
            return ACCEPTED
        if mode in (FlightMode.MISSION, FlightMode.RTL, FlightMode.TAKEOFF) and self._gps_lost_since is not None:
            return self._refuse(f"{mode.name} denied: no GPS")
        if mode == FlightMode.RTL and not self._in_air:
            return self._refuse("RTL denied: landed")
        if mode == FlightMode.RTL and self.home is None:
            return self._refuse("RTL denied: no home position")
        self._enter(mode, "")
        return ACCEPTED

    def takeoff(self, alt_rel_m: float | None = None) -> CommandResult:
        """TAKEOFF mode to `alt_rel_m` above home (None or NaN: MIS_TAKEOFF_ALT)."""
        if alt_rel_m is not None and math.isfinite(alt_rel_m):
            spec = self.params.spec("MIS_TAKEOFF_ALT")
            if not spec.min <= alt_rel_m <= spec.max:
                return self._refuse(f"Takeoff denied: altitude {alt_rel_m:.1f} m out of range")
            self._takeoff_alt_rel_m = alt_rel_m
        else:
            self._takeoff_alt_rel_m = None
        if self.mode == FlightMode.TAKEOFF:
            # A repeated takeoff (new altitude, or MAVSDK's retransmission) restarts the climb.
            self._enter(FlightMode.TAKEOFF, "")
            return ACCEPTED
        return self.set_mode(FlightMode.TAKEOFF)

    def hold(self) -> CommandResult:
        """HOLD (PX4 AUTO.LOITER)."""
        return self.set_mode(FlightMode.HOLD)

    def land(self) -> CommandResult:
        """LAND here (always allowed)."""
        return self.set_mode(FlightMode.LAND)

    def rtl(self) -> CommandResult:
        """Return to launch and land."""
        return self.set_mode(FlightMode.RTL)

    def goto(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> CommandResult:
        """Fly to a point and hold there (DO_REPOSITION; HOLD mode). NaN altitude keeps the height."""
        if not self._in_air:
            return self._refuse("Reposition denied: landed")
        nav = self._inp.nav
        if nav.origin_lat_deg is None or not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
            return self._refuse("Reposition denied: no global position", MavResult.DENIED)
        origin = self._origin()
        ned = geodesy.geodetic_to_ned(lat_deg, lon_deg, origin.alt_amsl_m, origin)
        n, e = float(ned[0]), float(ned[1])
        d = origin.alt_amsl_m - alt_amsl_m if math.isfinite(alt_amsl_m) else self._pos()[2]
        self._enter(FlightMode.HOLD, "")
        self.goal = self._fly_to((n, e, d))
        return ACCEPTED

    def start_mission(self, first_seq: int | None = None) -> CommandResult:
        """MISSION_START: make `first_seq` current (None: keep), arm if needed, fly the mission."""
        if not self.mission.items:
            return self._refuse("Mission start denied: no mission", MavResult.DENIED)
        if first_seq is not None and not self.mission.set_current(first_seq):
            return self._refuse(f"Mission start denied: no item {first_seq}", MavResult.DENIED)
        if self.mission.state == MissionState.COMPLETE:
            self.mission.set_current(0)
        if not self.armed:
            reason = self.arm_refusal()
            if reason:
                return self._refuse(f"Mission start denied: {reason}")
            self._enter(FlightMode.MISSION, "")
            return self.arm()
        if self.mode == FlightMode.MISSION:
            if self._climb is None:  # a repeat during the initial climb leaves it alone
                self._enter(FlightMode.MISSION, "")
            return ACCEPTED
        return self.set_mode(FlightMode.MISSION)

    def set_cruise_speed(self, speed_mps: float) -> CommandResult:
        """DO_CHANGE_SPEED as a command: set MPC_XY_CRUISE (-1 or NaN: no change)."""
        if not math.isfinite(speed_mps) or speed_mps < 0:
            return ACCEPTED
        result = self.params.set("MPC_XY_CRUISE", speed_mps)
        if not result.ok:
            return self._refuse(f"Speed change denied: {result.reason}", MavResult.DENIED)
        return ACCEPTED

    # ------------------------------------------------------------ mission
    def set_mission(self, items: Sequence[MissionItem]) -> tuple[MissionResult, str]:
        """Store a mission after validating it (empty = clear).

        Returns:
            (ACCEPTED, "") or the MISSION_ACK code and reason; a refused mission
            leaves the old one in place.
        """
        problem = check_mission(items)
        if problem is not None:
            return problem.result, problem.reason
        was_flying = self.mode == FlightMode.MISSION and self.mission.state == MissionState.ACTIVE
        self.mission.set_items(items)
        if was_flying:
            if self.mission.items:
                self._enter(FlightMode.MISSION, "")
            else:
                self._enter(FlightMode.HOLD, "")
        return MissionResult.ACCEPTED, ""

    def set_fence(self, items: Sequence[MissionItem]) -> tuple[MissionResult, str]:
        """Store a geofence (MISSION_TYPE_FENCE items; empty = clear); a refusal keeps the old one."""
        return self._store("fence_items", check_fence, items)

    def set_rally(self, items: Sequence[MissionItem]) -> tuple[MissionResult, str]:
        """Store rally points (MISSION_TYPE_RALLY items; empty = clear); a refusal keeps the old ones."""
        return self._store("rally_items", check_rally, items)

    def _store(self, attr: str, check: Callable, items: Sequence[MissionItem]) -> tuple[MissionResult, str]:
        problem = check(items)
        if problem is not None:
            return problem.result, problem.reason
        setattr(self, attr, tuple(items))
        self._fence = None  # rebuilt from fence_items on the next tick
        return MissionResult.ACCEPTED, ""

    def clear_mission(self) -> None:
        """Drop the mission (MISSION_CLEAR_ALL); a vehicle flying it holds."""
        self.set_mission(())

    def set_current(self, seq: int) -> CommandResult:
        """Make `seq` the current item; does not change the mode (common.xml)."""
        if not self.mission.set_current(seq):
            return self._refuse(f"WP CURR CMD: Not in list ({seq})", MavResult.DENIED)
        if self.mode == FlightMode.MISSION and self._in_air and self._climb is None:
            self._enter(FlightMode.MISSION, "")
        return ACCEPTED

    # --------------------------------------------------------- GCS link
    def on_gcs_heartbeat(self) -> None:
        """A ground-station heartbeat arrived (now)."""
        self._gcs_heard_s = self._t_s

    def set_gcs_silence(self, silence_s: float | None) -> None:
        """Seconds since the last ground-station heartbeat (None: never heard one)."""
        self._gcs_heard_s = None if silence_s is None else self._t_s - silence_s

    # ------------------------------------------------------------ entering modes
    def _enter(self, mode: FlightMode, why: str) -> None:
        if self.mode == FlightMode.MISSION and mode != FlightMode.MISSION:
            self.mission.pause()
        if mode != self.mode:
            text = f"Mode {mode.name}" + (f": {why}" if why else "")
            self._emit(EventKind.MODE_CHANGED, Severity.INFO, text)
        self.mode = mode
        self._climb = None
        self._rtl_phase = ""
        if not self.armed:
            self.goal = Goal(GoalKind.IDLE)
            return
        if mode == FlightMode.HOLD:
            self.goal = self._fly_to(self._braking_point()) if self._in_air else Goal(GoalKind.IDLE)
        elif mode == FlightMode.TAKEOFF:
            alt = self._takeoff_alt_rel_m or float(self.params["MIS_TAKEOFF_ALT"])
            self._start_climb(alt)
        elif mode == FlightMode.MISSION:
            if self.mission.state == MissionState.COMPLETE:
                self.mission.set_current(0)
            if not self._in_air:
                for seq in self.mission.reach_items_already_here(self._pos(), self.params, self.item_to_ned):
                    self._emit(EventKind.ITEM_REACHED, Severity.INFO, f"Reached item {seq}", seq)
                first_alt = self.mission.first_position_alt_rel_m(self.item_to_ned, self._home_ned()[2]) or 0.0
                self._start_climb(max(float(self.params["MIS_TAKEOFF_ALT"]), first_alt))
            else:
                self.mission.pause()
                self._mission_step()
        elif mode == FlightMode.RTL:
            self._rtl_start()
        elif mode == FlightMode.LAND:
            if self._in_air:
                n, e, _ = self._pos()
                self.goal = self._land_goal((n, e, 0.0))
            else:
                self.goal = Goal(GoalKind.IDLE)
                self._t_landed_person_s = self._person_s()

    def _land_goal(self, point: Vec3) -> Goal:
        self.landed_state = LandedState.LANDING if self._in_air else self.landed_state
        return Goal(
            GoalKind.LAND,
            target_ned_m=point,
            speed_down_mps=float(self.params["MPC_LAND_SPEED"]),
            xy_position_valid=self._xy_valid(),
        )

    def _start_climb(self, alt_rel_m: float) -> None:
        """Climb straight up to `alt_rel_m` above home (a takeoff when on the ground)."""
        n, e, _ = self._pos()
        target = (n, e, self._home_ned()[2] - alt_rel_m)
        self.goal = self._fly_to(target, speed_up_mps=float(self.params["MPC_TKO_SPEED"]))
        self._climb = self.goal
        if self._in_air:
            return
        self._in_air = True
        self._took_off = True
        self._t_maybe_landed_s = None
        self.landed_state = LandedState.TAKEOFF
        self._emit(EventKind.TAKEOFF, Severity.INFO, f"Takeoff to {alt_rel_m:.1f} m")

    def _rtl_start(self) -> None:
        home = self._home_ned()
        alt = max(float(self.params["RTL_RETURN_ALT"]), self.alt_rel_m())
        n, e, _ = self._pos()
        self._rtl_alt_d = home[2] - alt
        self._rtl_dest = self._rtl_destination(n, e)
        self._rtl_phase = "climb"
        self.goal = self._fly_to((n, e, self._rtl_alt_d))

    def _rtl_destination(self, n: float, e: float) -> Vec3:
        """Home, or the nearest rally point when it is closer than home (PX4's RTL_TYPE 0)."""
        home = self._home_ned()
        best, best_m, best_seq = home, math.hypot(n - home[0], e - home[1]), -1
        for item in self.rally_items:
            rn, re_, _ = self.item_to_ned(item)
            d_m = math.hypot(n - rn, e - re_)
            if d_m < best_m:
                best, best_m, best_seq = (rn, re_, home[2]), d_m, item.seq
        if best_seq >= 0:
            self._emit(EventKind.WARNING, Severity.INFO, f"RTL: to rally point {best_seq}, {best_m:.0f} m")
        return best

    # ----------------------------------------------------------------- tick
    def update(self, inp: AutopilotInputs) -> Goal:
        """One autopilot tick (10 Hz): failsafes, land detection, mode logic.

        Args:
            inp: this tick's inputs.

        Returns:
            The goal for guidance (the same object while nothing changed).
        """
        self._t_s = inp.t_s
        self._inp = inp
        if inp.battery is not None:
            self._battery = inp.battery
        if self.armed:
            self._check_failsafes(inp)
            self._detect_landing(inp)
        self._check_geofence()
        if self.armed:
            self._run_mode()
            self._auto_disarm()
        if self.goal.kind != GoalKind.IDLE and self.goal.xy_position_valid != self._xy_valid():
            self.goal = dataclasses.replace(self.goal, start_ned_m=None, xy_position_valid=self._xy_valid())
        return self.goal

    def _run_mode(self) -> None:
        if not self._in_air:
            return
        d = self._pos()[2]
        if self._climb is not None:
            if abs(d - self._climb.target_ned_m[2]) < CLIMB_DONE_M:
                climb, self._climb = self._climb, None
                self.landed_state = LandedState.IN_AIR
                if self.mode == FlightMode.TAKEOFF:
                    self._enter(FlightMode.HOLD, "takeoff done")
                    self.goal = self._fly_to(climb.target_ned_m)
                elif self.mode == FlightMode.MISSION:
                    self.mission.pause()
                    self._mission_step()
            return
        if self.mode == FlightMode.MISSION and self.mission.state != MissionState.COMPLETE:
            self._mission_step()
        elif self.mode == FlightMode.RTL:
            self._rtl_step()

    def _mission_step(self) -> None:
        was_complete = self.mission.state == MissionState.COMPLETE
        step = self.mission.step(self._t_s, self._pos(), self.params, self.item_to_ned, self._xy_valid())
        for seq in step.reached:
            self._emit(EventKind.ITEM_REACHED, Severity.INFO, f"Reached item {seq}", seq)
        self.goal = step.goal
        if step.handover == Handover.LAND:
            self.landed_state = LandedState.LANDING
        elif step.handover == Handover.RTL:
            self._finish_mission(was_complete)
            self._enter(FlightMode.RTL, "mission item")
        elif step.handover == Handover.FINISHED:
            self._finish_mission(was_complete)
            if int(self.params["MIS_RTL_AFTER"]) and self._in_air:
                self._enter(FlightMode.RTL, "mission finished")

    def _finish_mission(self, was_complete: bool) -> None:
        if not was_complete:
            self._emit(
                EventKind.MISSION_FINISHED, Severity.INFO, "Mission finished", self.mission.last_reached
            )

    def _rtl_step(self) -> None:
        n, e, d = self._pos()
        home = self._rtl_dest
        if self._rtl_phase == "climb" and abs(d - self._rtl_alt_d) < 1.0:
            self._rtl_phase = "return"
            self.goal = self._fly_to((home[0], home[1], self._rtl_alt_d))
        elif self._rtl_phase == "return" and math.hypot(n - home[0], e - home[1]) < RTL_HOME_RADIUS_M:
            self._rtl_phase = "delay"
            self._t_rtl_phase_s = self._t_s
        elif self._rtl_phase == "delay" and self._t_s - self._t_rtl_phase_s >= float(
            self.params["RTL_LAND_DELAY"]
        ):
            self._rtl_phase = "land"
            self.goal = self._land_goal(home)

    # ------------------------------------------------------------ land detector
    def _detect_landing(self, inp: AutopilotInputs) -> None:
        if not self._in_air or self._climb is not None:
            self._t_maybe_landed_s = None
            self._land_heights.clear()
            return
        nav = inp.nav
        v = nav.vel_ned_mps
        landing = self.goal.kind == GoalKind.LAND
        descending_goal = landing or self.alt_rel_m() < 1.0
        still = (
            abs(float(v[2])) < LAND_VERT_SPEED_MPS
            and math.hypot(float(v[0]), float(v[1])) < LAND_HORIZ_SPEED_MPS
        )
        if descending_goal and still and inp.thrust_fraction_of_hover < LAND_THRUST_FRACTION:
            if self._t_maybe_landed_s is None:
                self._t_maybe_landed_s = inp.t_s
            elif inp.t_s - self._t_maybe_landed_s >= LAND_DETECT_TIME_S:
                self._on_landed()
                return
        else:
            self._t_maybe_landed_s = None
        heights = self._land_heights
        if not landing:
            heights.clear()
            return
        heights.append((inp.t_s, float(nav.pos_ned_m[2])))
        while heights and inp.t_s - heights[0][0] > LAND_STALL_TIME_S + 1e-6:
            heights.popleft()
        span_s = inp.t_s - heights[0][0]
        if span_s >= LAND_STALL_TIME_S - 1e-6:
            downs = [d for _, d in heights]
            if max(downs) - min(downs) < LAND_STALL_M:
                self._on_landed()

    def _on_landed(self) -> None:
        self._in_air = False
        self._t_maybe_landed_s = None
        self._land_heights.clear()
        self._t_landed_person_s = self._person_s()
        self.landed_state = LandedState.ON_GROUND
        self.goal = Goal(GoalKind.IDLE)
        self._emit(EventKind.LANDED, Severity.INFO, "Landing detected")
        if self.mode == FlightMode.MISSION:
            self.mission.on_landed()
            self._mission_step()
            self.goal = Goal(GoalKind.IDLE)

    def _auto_disarm(self) -> None:
        if self._in_air:
            return
        delay_land = float(self.params["COM_DISARM_LAND"])
        delay_pre = float(self.params["COM_DISARM_PRFLT"])
        now = self._person_s()
        if self._took_off and delay_land >= 0 and now - self._t_landed_person_s >= delay_land:
            self._disarm("Disarmed by landing")
        elif not self._took_off and delay_pre >= 0 and now - self._t_armed_person_s >= delay_pre:
            self._disarm("Disarmed: no takeoff")

    # -------------------------------------------------------------- failsafes
    def _failsafe(self, mode: FlightMode, text: str, keep_rank: int | None = None) -> None:
        """Switch to a failsafe mode unless an equally or more drastic one is flying.

        Args:
            mode: HOLD, RTL or LAND.
            text: the STATUSTEXT line.
            keep_rank: modes of at least this rank are kept (default: mode's own rank).
        """
        rank = {FlightMode.HOLD: 1, FlightMode.RTL: 2, FlightMode.LAND: 3}
        self._emit(EventKind.FAILSAFE, Severity.CRITICAL, text)
        if mode == FlightMode.RTL and (self.home is None or self._gps_lost_since is not None):
            mode = FlightMode.LAND
        if rank.get(self.mode, 0) >= (keep_rank or rank[mode]):
            return
        self._enter(mode, text)

    def active_failsafes(self) -> tuple[str, ...]:
        """Names of the failsafe conditions present now."""
        names = []
        if self._gps_lost_since is not None:
            names.append("gps_lost")
        if self._est_failsafe:
            names.append("estimator_unhealthy")
        if self._link_lost:
            names.append("link_lost")
        if self._battery_level >= 2:
            names.append(("", "", "battery_critical", "battery_emergency")[self._battery_level])
        if self._breach and int(self.params["GF_ACTION"]) >= GfAction.HOLD:
            names.append("geofence_breach")
        return tuple(names)

    def _check_failsafes(self, inp: AutopilotInputs) -> None:
        p = self.params
        t = inp.t_s
        nav = inp.nav
        in_air = self._in_air
        # GPS lost: hold on flow + baro, land after COM_GPS_LOSS_T.
        gps_ok = t - inp.t_last_gps_fix_s <= float(p["COM_POS_FS_DELAY"])
        if not gps_ok and self._gps_lost_since is None and in_air:
            self._gps_lost_since = t
            # Hold even out of RTL (which needs GPS); only a landing is kept.
            self._failsafe(FlightMode.HOLD, "GPS lost: holding on flow and baro", keep_rank=3)
        elif gps_ok and self._gps_lost_since is not None:
            self._gps_lost_since = None
            self._emit(EventKind.WARNING, Severity.NOTICE, "GPS regained")
        if (
            self._gps_lost_since is not None
            and in_air
            and self.mode != FlightMode.LAND
            and t - self._gps_lost_since >= float(p["COM_GPS_LOSS_T"])
        ):
            self._failsafe(FlightMode.LAND, "GPS lost too long: landing")
        # Estimator unhealthy: land.
        horiz_needed = self._gps_lost_since is None
        healthy = (
            inp.estimator_ok
            and nav.attitude_valid
            and nav.velocity_valid
            and nav.pos_vert_valid
            and (nav.pos_horiz_valid or not horiz_needed)
        )
        if healthy:
            self._est_bad_since = None
            self._est_failsafe = False
        elif self._est_bad_since is None:
            self._est_bad_since = t
        if (
            not healthy
            and in_air
            and not self._est_failsafe
            and t - self._est_bad_since >= float(p["COM_EST_FS_T"])
        ):
            self._est_failsafe = True
            self._failsafe(FlightMode.LAND, "Estimator unhealthy: landing")
        # Ground link lost.
        if self._gcs_heard_s is not None:
            silent = t - self._gcs_heard_s > float(p["COM_DL_LOSS_T"])
            if silent and not self._link_lost:
                self._link_lost = True
                action = int(p["NAV_DLL_ACT"])
                if in_air and action:
                    mode = {1: FlightMode.HOLD, 2: FlightMode.RTL, 3: FlightMode.LAND}[action]
                    self._failsafe(mode, f"Ground link lost: {mode.name}")
                else:
                    self._emit(EventKind.WARNING, Severity.WARNING, "Ground link lost")
            elif not silent and self._link_lost:
                self._link_lost = False
                self._emit(EventKind.WARNING, Severity.NOTICE, "Ground link regained")
        # Battery.
        if self._battery is not None:
            rem = self._battery.remaining
            level = 0
            if rem <= float(p["BAT_EMERGEN_THR"]):
                level = 3
            elif rem <= float(p["BAT_CRIT_THR"]):
                level = 2
            elif rem <= float(p["BAT_LOW_THR"]):
                level = 1
            if level > self._battery_level:
                self._battery_level = level
                self._battery_action(level, rem, in_air)

    # -------------------------------------------------------------- geofence
    def fence_enabled(self) -> bool:
        """The geofence is in force (GF_ACTION not 0): the ceiling always, zones and GF_MAX_HOR_DIST if set."""
        return int(self.params["GF_ACTION"]) != GfAction.NONE

    def _fence_breach(self) -> str | None:
        """Why the estimate breaches the fence now ("" when it does not, None when it cannot tell)."""
        if self._inp is None or not self._inp.nav.pos_vert_valid:
            return None
        p = self.params
        if self.home is not None and self.alt_rel_m() > float(p["GF_MAX_VER_DIST"]):
            return f"{self.alt_rel_m():.0f} m above home, over GF_MAX_VER_DIST {float(p['GF_MAX_VER_DIST']):g} m"
        if not self._xy_valid():
            return None
        n, e, _ = self._pos()
        max_hor_m = float(p["GF_MAX_HOR_DIST"])
        if self.home is not None and max_hor_m > 0.0:
            home = self._home_ned()
            dist_m = math.hypot(n - home[0], e - home[1])
            if dist_m > max_hor_m:
                return f"{dist_m:.0f} m from home, over GF_MAX_HOR_DIST {max_hor_m:g} m"
        if not self.fence_items or self._inp.nav.origin_lat_deg is None:
            return ""
        nav = self._inp.nav
        origin = (nav.origin_lat_deg, nav.origin_lon_deg, nav.origin_alt_m)
        if self._fence is None or origin != self._fence_origin:
            self._fence = Geofence.zones_from(self.fence_items, self.item_to_ned)
            self._fence_origin = origin
        return self._fence.outside(n, e)

    def _check_geofence(self) -> None:
        """On a new breach act on GF_ACTION (in the air); say when the vehicle is back inside."""
        breach = self._fence_breach()
        if breach is None:  # no usable estimate: keep the last verdict
            return
        action = int(self.params["GF_ACTION"])
        if breach and not self._breach and action != GfAction.NONE:
            text = f"Geofence breached: {breach}"
            if action == GfAction.WARN or not (self.armed and self._in_air):
                self._emit(EventKind.WARNING, Severity.WARNING, text)
            elif action == GfAction.HOLD:
                self._failsafe(FlightMode.HOLD, text + ", holding")
            elif action == GfAction.RTL:
                self._failsafe(FlightMode.RTL, text + ", returning")
            else:
                self._failsafe(FlightMode.LAND, text + ", landing")
        elif self._breach and not breach and action != GfAction.NONE:
            self._emit(EventKind.WARNING, Severity.NOTICE, "Geofence: back inside")
        self._breach = breach

    def _battery_action(self, level: int, remaining: float, in_air: bool) -> None:
        action = int(self.params["COM_LOW_BAT_ACT"])
        name = ("", "low", "critical", "emergency")[level]
        text = f"Battery {name}: {remaining:.0%} remaining"
        if level == 1 or action == 0 or not in_air:
            self._emit(EventKind.WARNING, Severity.WARNING, text)
        elif level == 3 or action == 2:
            self._failsafe(FlightMode.LAND, text + ", landing")
        else:
            self._failsafe(FlightMode.RTL, text + ", returning")

    # -------------------------------------------------------------- snapshot
    @property
    def in_air(self) -> bool:
        """The land detector's verdict: flying (or taking off)."""
        return self._in_air

    def status(self) -> AutopilotStatus:
        """A frozen snapshot of the state the MAVLink layer streams."""
        refusal = self.arm_refusal() if not self.armed else ""
        return AutopilotStatus(
            t_s=self._t_s,
            mode=self.mode,
            armed=self.armed,
            landed_state=self.landed_state,
            mission_seq=self.mission.current,
            mission_total=len(self.mission.items),
            mission_state=self.mission.state,
            mission_active=self.mode == FlightMode.MISSION and self.mission.state == MissionState.ACTIVE,
            last_reached_seq=self.mission.last_reached,
            home=self.home,
            battery=self._battery,
            failsafe=self.active_failsafes(),
            arm_ready=self.armed or not refusal,
            arm_refusal=refusal,
            event_count=len(self._events),
            fence_enabled=self.fence_enabled(),
            fence_breach=self._breach if int(self.params["GF_ACTION"]) != GfAction.NONE else "",
        )
