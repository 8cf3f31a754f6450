"""Guidance: turns the autopilot's goal into a smooth position setpoint with feed-forward.

The autopilot (10 Hz) says *where* to go (`Goal`); guidance (50 Hz) moves a
setpoint "carrot" along the straight segment from the goal's start to its
target at the goal's speed, with acceleration limits, braking to stop at the
target, and never more than ``lookahead_m`` ahead of the vehicle along the
segment (the paper's "aim 3 m ahead"). The position controller tracks the
carrot with its velocity (and acceleration) as feed-forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class GoalKind(IntEnum):
    """What the vehicle should be doing."""

    IDLE = 0
    """On the ground: no setpoint (motors off or idle, per the armed state)."""
    FLY = 1
    """Move along the segment start -> target and stop there."""
    LAND = 2
    """Descend at the landing speed above the target's horizontal position."""


@dataclass(frozen=True, slots=True)
class Goal:
    """The autopilot's instruction to guidance; a new object restarts the segment.

    Attributes:
        kind: IDLE, FLY or LAND.
        target_ned_m: where to stop (FLY) or the touchdown point (LAND), NED m.
        start_ned_m: segment start, NED m; None starts from the current setpoint.
        speed_xy_mps: horizontal speed along the segment.
        speed_up_mps, speed_down_mps: vertical speed limits along the segment
            (speed_down_mps is the descent rate when landing).
        yaw_rad: heading to hold; NaN keeps the current heading setpoint.
        xy_position_valid: False flies horizontal velocity zero instead of a
            position (no horizontal position estimate).
    """

    kind: GoalKind
    target_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_ned_m: tuple[float, float, float] | None = None
    speed_xy_mps: float = 2.0
    speed_up_mps: float = 1.0
    speed_down_mps: float = 0.5
    yaw_rad: float = math.nan
    xy_position_valid: bool = True


class Guidance:
    """The carrot: setpoint arrays the position controller reads in place.

    Attributes:
        p_sp_ned_m, v_ff_ned_mps, a_ff_ned_mps2: (3,) setpoint and feed-forwards.
        yaw_sp_rad: heading setpoint.
        xy_pos_mode, z_pos_mode: whether each channel tracks a position.
    """

    def __init__(self) -> None:
        self.p_sp_ned_m = np.zeros(3)
        self.v_ff_ned_mps = np.zeros(3)
        self.a_ff_ned_mps2 = np.zeros(3)
        self.yaw_sp_rad = 0.0
        self.xy_pos_mode = True
        self.z_pos_mode = True
        self._goal: Goal | None = None
        self._a = (0.0, 0.0, 0.0)
        self._d = (0.0, 0.0, 0.0)
        self._length_m = 0.0
        self._s_m = 0.0
        self._u_mps = 0.0
        self._u_max_mps = 0.0
        self._a_max_mps2 = 1.0

    def reset(self, pos_ned_m: np.ndarray, yaw_rad: float) -> None:
        """Put the setpoint at the vehicle, at rest (on the ground, or before a takeoff)."""
        self.p_sp_ned_m[:] = pos_ned_m
        self.v_ff_ned_mps[:] = 0.0
        self.a_ff_ned_mps2[:] = 0.0
        self.yaw_sp_rad = yaw_rad
        self.xy_pos_mode = True
        self.z_pos_mode = True
        self._goal = None

    def _start(self, goal: Goal, acc_xy_mps2: float, acc_z_mps2: float) -> None:
        p = self.p_sp_ned_m
        a = goal.start_ned_m if goal.start_ned_m is not None else (p[0], p[1], p[2])
        b = goal.target_ned_m
        dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        if length < 1e-6:
            d = (0.0, 0.0, 0.0)
            u_max, a_max = 0.0, acc_xy_mps2
        else:
            d = (dx / length, dy / length, dz / length)
            dh = math.hypot(d[0], d[1])
            v_z = goal.speed_up_mps if d[2] < 0.0 else goal.speed_down_mps
            u_max = min(
                goal.speed_xy_mps / dh if dh > 1e-9 else math.inf,
                v_z / abs(d[2]) if abs(d[2]) > 1e-9 else math.inf,
            )
            a_max = min(
                acc_xy_mps2 / dh if dh > 1e-9 else math.inf,
                acc_z_mps2 / abs(d[2]) if abs(d[2]) > 1e-9 else math.inf,
            )
        s0 = (p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1] + (p[2] - a[2]) * d[2]
        v = self.v_ff_ned_mps
        u0 = v[0] * d[0] + v[1] * d[1] + v[2] * d[2]
        self._a, self._d, self._length_m = a, d, length
        self._s_m = min(max(s0, 0.0), length)
        self._u_mps = min(max(u0, 0.0), u_max)
        self._u_max_mps, self._a_max_mps2 = u_max, a_max

    def update(
        self,
        goal: Goal,
        pos_ned_m: np.ndarray,
        dt_s: float,
        acc_xy_mps2: float,
        acc_z_mps2: float,
        lookahead_m: float,
    ) -> None:
        """Advance the setpoint by one position-loop tick.

        Args:
            goal: the autopilot's current goal (a new object restarts the segment).
            pos_ned_m: estimated position NED, m.
            dt_s: tick length, s.
            acc_xy_mps2, acc_z_mps2: setpoint acceleration limits.
            lookahead_m: largest lead of the setpoint over the vehicle along the segment.
        """
        if goal.kind == GoalKind.IDLE:
            self.reset(pos_ned_m, self.yaw_sp_rad)
            return
        new_goal = goal is not self._goal
        self._goal = goal
        if not math.isnan(goal.yaw_rad):
            self.yaw_sp_rad = goal.yaw_rad
        p, v, acc = self.p_sp_ned_m, self.v_ff_ned_mps, self.a_ff_ned_mps2
        if goal.kind == GoalKind.LAND:
            self.xy_pos_mode = goal.xy_position_valid
            self.z_pos_mode = False
            if new_goal:
                p[0], p[1] = goal.target_ned_m[0], goal.target_ned_m[1]
            v[0] = v[1] = 0.0
            acc[:] = 0.0
            v[2] = min(v[2] + acc_z_mps2 * dt_s, goal.speed_down_mps)
            p[2] = pos_ned_m[2]
            if not goal.xy_position_valid:
                p[0], p[1] = pos_ned_m[0], pos_ned_m[1]
            return
        if new_goal or not self.z_pos_mode:
            if not self.z_pos_mode:
                p[2] = pos_ned_m[2]
            self._start(goal, acc_xy_mps2, acc_z_mps2)
        self.xy_pos_mode = goal.xy_position_valid
        self.z_pos_mode = True
        a, d = self._a, self._d
        remaining = self._length_m - self._s_m
        u_stop = math.sqrt(2.0 * self._a_max_mps2 * max(remaining, 0.0))
        u_target = min(self._u_max_mps, u_stop)
        u_old = self._u_mps
        if u_old < u_target:
            u = min(u_old + self._a_max_mps2 * dt_s, u_target)
        else:
            u = u_target
        # Python floats: numpy scalar arithmetic costs several times more (same IEEE results).
        x0, x1, x2 = float(pos_ned_m[0]), float(pos_ned_m[1]), float(pos_ned_m[2])
        s_proj = (x0 - a[0]) * d[0] + (x1 - a[1]) * d[1] + (x2 - a[2]) * d[2]
        s = min(self._s_m + u * dt_s, self._length_m, max(s_proj + lookahead_m, self._s_m))
        if s >= self._length_m:
            u = 0.0
        self._s_m, self._u_mps = s, u
        du = min(max((u - u_old) / dt_s, -self._a_max_mps2), self._a_max_mps2)
        for i in range(3):
            p[i] = a[i] + s * d[i]
            v[i] = u * d[i]
            acc[i] = du * d[i]
        if not goal.xy_position_valid:
            p[0], p[1] = pos_ned_m[0], pos_ned_m[1]
            v[0] = v[1] = acc[0] = acc[1] = 0.0
