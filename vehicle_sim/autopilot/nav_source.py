"""Which navigation solution guidance and control fly on: the board's own estimator's, or a companion's.

`vehicle-sim run --nav external` is PX4's ``EKF2_EV_CTRL`` idea without a
second filter: while a companion computer's ODOMETRY keeps arriving, the flight
computer flies on it, and its own SR-CDKF keeps running beside it as a monitor
(its health is still what ESTIMATOR_STATUS reports and the arming checks read).
`NavSelector` is the whole seam: the flight computer asks it, instead of the
estimator, for the solution (`FlightComputer.nav_source`).

Latency: a pose is taken as valid when it arrived, and carried forward to each
later control tick by what the own estimator did since (position, velocity and
the body-frame attitude change): PX4's output-predictor idea, with the monitor
as the propagator. What the pose cannot carry (gyro and accelerometer biases,
the geodetic origin, which ODOMETRY is about) comes from the own estimator.

Failsafe: the pose is fresh while the last one is younger than `TIMEOUT_S` of
wall clock (a companion's silence is real time: ``--speed`` must not change it).
A stale pose falls back to the own estimate at once; `RECOVER_MESSAGES` fresh
poses in a row bring the companion's back. `update` returns what to say each
time, with how far apart the two estimates were. Where they disagree the switch
would be a step in the position flown on, so the difference is blended out
over `BLEND_S` (the idea of PX4's position-reset handling): the vehicle moves
to where the new source wants it at a walking pace instead of jumping.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vehicle_sim.autopilot.flight_computer import NavEstimator
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.quat import qmul_wxyz

#: Wall seconds without a companion pose after which the own estimate is flown on, s.
TIMEOUT_S = 0.5
#: Consecutive fresh poses (each within `TIMEOUT_S` of the previous) before flying on them again.
RECOVER_MESSAGES = 5
#: Flight-computer time over which the position difference at a switch is blended out, s.
BLEND_S = 5.0


@dataclass(frozen=True, slots=True)
class ExternalPose:
    """A companion's estimate in the flight computer's local frame (about its GPS_GLOBAL_ORIGIN).

    Attributes:
        pos_ned_m, vel_ned_mps: (3,) position and velocity, NED, m and m/s.
        q_wxyz: (4,) unit quaternion body FRD -> NED.
        pos_horiz_accuracy_m, pos_vert_accuracy_m: 1-sigma, m (NaN: not given).
    """

    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    pos_horiz_accuracy_m: float
    pos_vert_accuracy_m: float


class NavSelector:
    """The companion's pose while it is fresh, else the own estimate.

    Args:
        estimator: the flight computer's own estimator (kept running as the monitor).
        timeout_s: see `TIMEOUT_S`.
        recover_messages: see `RECOVER_MESSAGES`.
    """

    def __init__(self, estimator: NavEstimator, timeout_s: float = TIMEOUT_S,
                 recover_messages: int = RECOVER_MESSAGES) -> None:  # fmt: skip
        self.estimator = estimator
        self.timeout_s = timeout_s
        self.recover_messages = recover_messages
        self.external = False  # flying on the companion's pose
        self.poses = 0
        self._pose: ExternalPose | None = None
        self._own_at_pose: NavSolution | None = None
        self._wall_last_s = -math.inf
        self._streak = 0
        self._blend_m = np.zeros(3)  # position difference (old source - new) at the last switch
        self._t_switch_s = -math.inf

    def on_pose(self, pose: ExternalPose, wall_s: float) -> None:
        """Take a companion pose that arrived at wall time `wall_s` (valid now, flight-computer time)."""
        self._streak = self._streak + 1 if wall_s - self._wall_last_s <= self.timeout_s else 1
        self._pose = pose
        self._own_at_pose = self.estimator.solution()
        self._wall_last_s = wall_s
        self.poses += 1

    def update(self, wall_s: float) -> str | None:
        """Switch source if due at wall time `wall_s`; the sentence to say when it switched, else None."""
        fresh = wall_s - self._wall_last_s <= self.timeout_s
        if self.external and not fresh:
            text = f"Nav: companion ODOMETRY lost for {self.timeout_s:.1f} s: flying on own estimate"
        elif not self.external and fresh and self._streak >= self.recover_messages:
            text = "Nav: flying on the companion's ODOMETRY (own estimate monitoring)"
        else:
            return None
        before = self.solution()
        self.external = not self.external
        self._t_switch_s = -math.inf
        after = self.solution()
        self._blend_m = before.pos_ned_m - after.pos_ned_m
        self._t_switch_s = after.t_s
        apart = float(np.linalg.norm(self._blend_m))
        return f"{text} ({apart:.1f} m apart)"

    def solution(self) -> NavSolution:
        """The solution to fly on now."""
        own = self.estimator.solution()
        left = 1.0 - (own.t_s - self._t_switch_s) / BLEND_S
        if not self.external:
            if left <= 0.0:
                return own
            pos = own.pos_ned_m + left * self._blend_m
            pos.setflags(write=False)
            return dataclasses.replace(own, pos_ned_m=pos)
        pose, ref = self._pose, self._own_at_pose
        pos = pose.pos_ned_m + (own.pos_ned_m - ref.pos_ned_m) + max(left, 0.0) * self._blend_m
        vel = pose.vel_ned_mps + (own.vel_ned_mps - ref.vel_ned_mps)
        # body-frame rotation the own estimate saw since the pose: conj(q_ref) (x) q_own
        rw, rx, ry, rz = (float(v) for v in ref.q_wxyz)
        dq = qmul_wxyz(rw, -rx, -ry, -rz, *(float(v) for v in own.q_wxyz))
        q = np.array(qmul_wxyz(*(float(v) for v in pose.q_wxyz), *dq))
        q /= math.sqrt(float(q @ q))
        h_acc = pose.pos_horiz_accuracy_m if math.isfinite(pose.pos_horiz_accuracy_m) else own.pos_horiz_accuracy_m
        v_acc = pose.pos_vert_accuracy_m if math.isfinite(pose.pos_vert_accuracy_m) else own.pos_vert_accuracy_m
        for a in (pos, vel, q):
            a.setflags(write=False)
        return dataclasses.replace(
            own, pos_ned_m=pos, vel_ned_mps=vel, q_wxyz=q, pos_horiz_accuracy_m=h_acc, pos_vert_accuracy_m=v_acc,
            attitude_valid=True, velocity_valid=True, pos_horiz_valid=True, pos_vert_valid=True,
        )  # fmt: skip
