"""Mission executor: walks the item list and says where to fly (PX4 navigator's mission part).

Rules (the issue and the paper): an item counts as reached when the estimated
horizontal distance to it is inside its acceptance radius (param2, else
``NAV_ACC_RAD``, the paper's 3 m) and the altitude error is under
``NAV_MC_ALT_RAD`` (1 m); an item already inside its radius when it becomes
current is reached at once. NAV_WAYPOINT holds param1 seconds after arrival
and sets the heading from param4; NAV_LOITER_TIME holds param1 seconds;
NAV_DELAY waits param1 seconds where it is; DO_CHANGE_SPEED sets the cruise
speed; camera and gimbal items are accepted and skipped; NAV_LAND flies over
its point and lands; NAV_RETURN_TO_LAUNCH hands over to RTL.

The executor is passive: `step` is called at the autopilot rate with the
estimated position and returns the goal for guidance plus what happened.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

from vehicle_sim.autopilot.mission import SKIPPED_COMMANDS, MavCmd, MissionItem
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import MissionState
from vehicle_sim.control.guidance import Goal, GoalKind

Vec3 = tuple[float, float, float]


class Handover(Enum):
    """What the executor asks the autopilot to do beyond flying its goal."""

    NONE = "none"
    LAND = "land"
    RTL = "rtl"
    FINISHED = "finished"


@dataclass(frozen=True, slots=True)
class ExecutorStep:
    """Result of one `MissionExecutor.step`.

    Attributes:
        goal: the goal to fly (the same object while nothing changed).
        reached: seqs reached during this step, in order.
        handover: a request to the autopilot (land, RTL, finished).
    """

    goal: Goal
    reached: tuple[int, ...]
    handover: Handover


class _Phase(Enum):
    GOTO = "goto"
    HOLD = "hold"
    LANDING = "landing"


class MissionExecutor:
    """Mission progress: stored items, current seq, state, and the item being flown."""

    def __init__(self) -> None:
        self.items: tuple[MissionItem, ...] = ()
        self.current = 0
        self.state = MissionState.NO_MISSION
        self.last_reached = -1
        self._speed_override_mps: float | None = None
        self._phase = _Phase.GOTO
        self._t_phase_s = 0.0
        self._prev_target: Vec3 | None = None
        self._target: Vec3 | None = None
        self._goal: Goal | None = None

    def set_items(self, items: Sequence[MissionItem]) -> None:
        """Store a validated mission; current = the item flagged current, else 0."""
        self.items = tuple(items)
        flagged = [it.seq for it in self.items if it.current]
        self.current = flagged[0] if flagged else 0
        self.state = MissionState.NOT_STARTED if self.items else MissionState.NO_MISSION
        self.last_reached = -1
        self._speed_override_mps = None
        self._restart()

    def set_current(self, seq: int) -> bool:
        """Jump to item `seq`; False (and no change) when it is not in the mission."""
        if not 0 <= seq < len(self.items):
            return False
        self.current = seq
        if self.state == MissionState.COMPLETE:
            self.state = MissionState.NOT_STARTED
        self._restart()
        return True

    def _restart(self) -> None:
        self._phase = _Phase.GOTO
        self._prev_target = None
        self._target = None
        self._goal = None

    def pause(self) -> None:
        """The vehicle left MISSION mode: PAUSED once it had started."""
        if self.state == MissionState.ACTIVE:
            self.state = MissionState.PAUSED
        self._restart()

    def first_position_alt_rel_m(self, to_ned: Callable[[MissionItem], Vec3], home_d_m: float) -> float | None:
        """Height above home of the first positional item from the current one, or None.

        Args:
            to_ned: converts an item to NED, honouring its frame (AMSL or relative).
            home_d_m: home's down coordinate in the same NED frame, m.
        """
        for item in self.items[self.current :]:
            if item.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_TAKEOFF):
                d = to_ned(item)[2]
                return home_d_m - d if math.isfinite(d) else None
        return None

    def reach_items_already_here(
        self, pos_ned_m: Sequence[float], params: ParamStore, to_ned: Callable[[MissionItem], Vec3]
    ) -> tuple[int, ...]:
        """Count as reached the leading waypoints the vehicle already stands on.

        A ground station that uploads a .waypoints file's home row as item 0 (as
        MAVProxy does) starts the mission on top of it; PX4 reaches it at once
        rather than climbing away first.

        Returns:
            The seqs reached.
        """
        reached: list[int] = []
        while self.current < len(self.items):
            item = self.items[self.current]
            if item.command != MavCmd.NAV_WAYPOINT or self._hold_time_s(item) > 0.0:
                break
            target = to_ned(item)
            if not all(math.isfinite(v) for v in target):
                break
            self._target = target
            if not self._is_reached(item, pos_ned_m, params):
                self._target = None
                break
            reached.append(item.seq)
            self.last_reached = item.seq
            self._advance()
        return tuple(reached)

    def on_landed(self) -> None:
        """The land detector fired while a NAV_LAND item was being flown."""
        if self._phase == _Phase.LANDING:
            self._phase = _Phase.HOLD
            self._t_phase_s = -math.inf

    def cruise_speed_mps(self, params: ParamStore) -> float:
        """Cruise speed now: the last DO_CHANGE_SPEED, else MPC_XY_CRUISE (within the limit)."""
        v = self._speed_override_mps or float(params["MPC_XY_CRUISE"])
        return min(v, float(params["MPC_XY_VEL_MAX"]))

    def step(
        self,
        t_s: float,
        pos_ned_m: Sequence[float],
        params: ParamStore,
        to_ned: Callable[[MissionItem], Vec3],
        xy_valid: bool,
    ) -> ExecutorStep:
        """Advance the mission at the autopilot rate.

        Args:
            t_s: flight-computer time, s.
            pos_ned_m: estimated position NED, m.
            params: the parameter table.
            to_ned: converts a positional item to NED (home and origin applied);
                NaN components mean "keep the current value".
            xy_valid: the horizontal position estimate can be flown on.

        Returns:
            The goal, the seqs reached now, and any handover.
        """
        self.state = MissionState.ACTIVE if self.items else MissionState.NO_MISSION
        reached: list[int] = []
        for _ in range(len(self.items) + 1):
            if self.current >= len(self.items):
                return self._finished(pos_ned_m, params, reached)
            item = self.items[self.current]
            cmd = item.command
            if cmd in SKIPPED_COMMANDS:
                self._advance()
                continue
            if cmd == MavCmd.DO_CHANGE_SPEED:
                speed = item.param2
                self._speed_override_mps = speed if math.isfinite(speed) and speed > 0 else None
                self._advance()
                continue
            if cmd == MavCmd.NAV_RETURN_TO_LAUNCH:
                reached.append(item.seq)
                self.last_reached = item.seq
                self.current = len(self.items) - 1
                self.state = MissionState.COMPLETE
                return ExecutorStep(self._hold_goal(pos_ned_m, params), tuple(reached), Handover.RTL)
            if self._target is None:
                self._begin_item(t_s, item, pos_ned_m, params, to_ned, xy_valid)
            if self._phase == _Phase.GOTO:
                if not self._is_reached(item, pos_ned_m, params):
                    return ExecutorStep(self._goal, tuple(reached), Handover.NONE)
                if cmd == MavCmd.NAV_LAND:
                    self._phase = _Phase.LANDING
                    self._goal = Goal(
                        GoalKind.LAND,
                        target_ned_m=self._target,
                        speed_down_mps=float(params["MPC_LAND_SPEED"]),
                        xy_position_valid=xy_valid,
                    )
                    return ExecutorStep(self._goal, tuple(reached), Handover.LAND)
                reached.append(item.seq)
                self.last_reached = item.seq
                self._phase = _Phase.HOLD
                self._t_phase_s = t_s
            if self._phase == _Phase.LANDING:
                return ExecutorStep(self._goal, tuple(reached), Handover.NONE)
            if t_s - self._t_phase_s < self._hold_time_s(item):
                return ExecutorStep(self._goal, tuple(reached), Handover.NONE)
            if cmd == MavCmd.NAV_LAND:
                reached.append(item.seq)
                self.last_reached = item.seq
            self._advance()
        return self._finished(pos_ned_m, params, reached)

    def _advance(self) -> None:
        if self._target is not None:
            self._prev_target = self._target
        self._target = None
        self._phase = _Phase.GOTO
        self.current += 1

    def _finished(
        self, pos_ned_m: Sequence[float], params: ParamStore, reached: list[int]
    ) -> ExecutorStep:
        self.current = max(len(self.items) - 1, 0)
        self.state = MissionState.COMPLETE
        return ExecutorStep(self._hold_goal(pos_ned_m, params), tuple(reached), Handover.FINISHED)

    def _hold_goal(self, pos_ned_m: Sequence[float], params: ParamStore) -> Goal:
        """Hold at the last target (or here when there was none)."""
        if self._goal is not None and self._goal.kind == GoalKind.FLY:
            return self._goal
        target = self._prev_target or (float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2]))
        self._goal = Goal(GoalKind.FLY, target_ned_m=target, speed_xy_mps=self.cruise_speed_mps(params))
        return self._goal

    @staticmethod
    def _hold_time_s(item: MissionItem) -> float:
        if item.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_DELAY):
            return item.param1 if math.isfinite(item.param1) else 0.0
        return 0.0

    def _begin_item(
        self,
        t_s: float,
        item: MissionItem,
        pos_ned_m: Sequence[float],
        params: ParamStore,
        to_ned: Callable[[MissionItem], Vec3],
        xy_valid: bool,
    ) -> None:
        here = (float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2]))
        if item.command == MavCmd.NAV_DELAY:
            target = self._prev_target or here
            self._phase = _Phase.HOLD
            self._t_phase_s = t_s
        else:
            raw = to_ned(item)
            hold_alt = self._prev_target[2] if self._prev_target else here[2]
            no_xy = item.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND) and item.x == 0 and item.y == 0
            n, e = (here[0], here[1]) if no_xy or math.isnan(raw[0]) else (raw[0], raw[1])
            d = raw[2] if math.isfinite(raw[2]) and item.command != MavCmd.NAV_LAND else hold_alt
            target = (n, e, d)
            self._phase = _Phase.GOTO
        yaw = math.nan
        if item.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME) and math.isfinite(item.param4):
            yaw = math.radians(item.param4)
        self._target = target
        self._goal = Goal(
            GoalKind.FLY,
            target_ned_m=target,
            start_ned_m=self._prev_target,
            speed_xy_mps=self.cruise_speed_mps(params),
            speed_up_mps=float(params["MPC_Z_VEL_MAX_UP"]),
            speed_down_mps=float(params["MPC_Z_VEL_MAX_DN"]),
            yaw_rad=yaw,
            xy_position_valid=xy_valid,
        )

    def acceptance_radius_m(self, item: MissionItem, params: ParamStore) -> float:
        """The item's horizontal acceptance radius: param2 when set, else NAV_ACC_RAD."""
        if item.command == MavCmd.NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0:
            return item.param2
        return float(params["NAV_ACC_RAD"])

    def _is_reached(self, item: MissionItem, pos_ned_m: Sequence[float], params: ParamStore) -> bool:
        target = self._target
        dn = pos_ned_m[0] - target[0]
        de = pos_ned_m[1] - target[1]
        dd = pos_ned_m[2] - target[2]
        radius = self.acceptance_radius_m(item, params)
        if item.command == MavCmd.NAV_LAND:
            return math.hypot(dn, de) < radius
        return math.hypot(dn, de) < radius and abs(dd) < float(params["NAV_MC_ALT_RAD"])
