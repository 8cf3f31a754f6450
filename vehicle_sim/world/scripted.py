"""A truth-fed scripted flyer: makes the world fly a planned trajectory without the flight computer.

It reads `TruthState` (so it lives in world/) and produces rotor-speed commands
with a geometric SE(3) controller (Lee et al. 2010, as RotorPy's SE3Control):
position/velocity PD with acceleration feed-forward -> thrust vector -> desired
attitude from the body z axis and the yaw -> attitude PD -> quad-X mixer inverse
(docs/sensors-and-vehicle.md section 6.3) -> Omega = sqrt(T_i / k_T).

Uses: the estimator's tests (a world flying a known trajectory, independent of
the real controller) and `vehicle-sim fly` before the flight computer exists.

A `FlightPlan` is: spool up on the ground, climb to the first setpoint's height,
fly the setpoints with minimum-jerk segments (each followed by its hold), come
back above the start, descend and switch the motors off on touchdown.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vehicle_sim.quat import cross3
from vehicle_sim.samples import Sample
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.config import check
from vehicle_sim.world.world import TruthState, World

PHASES = ("spool_up", "takeoff", "mission", "return", "land", "landed")
#: Depth below the ground the landing reference aims at, m (NED down).
LAND_BELOW_GROUND_M = 2.0


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One point of the plan.

    Attributes:
        pos_ned_m: target position NED about home, m (down negative in the air).
        yaw_deg: heading at the target, degrees clockwise from north.
        hold_s: time to hover there after arriving, s.
    """

    pos_ned_m: tuple[float, float, float]
    yaw_deg: float = 0.0
    hold_s: float = 0.0

    def __post_init__(self) -> None:
        check(self.hold_s >= 0.0, "hold_s", "must be >= 0")


@dataclass(frozen=True, slots=True)
class FlightPlan:
    """A scripted flight.

    Attributes:
        setpoints: the mission, flown in order after the climb.
        takeoff_alt_m: climb height above the start, m (the first target).
        spool_s: time to spin the motors up on the ground before lift-off, s.
        cruise_mps: mean speed of each mission segment, m/s (a minimum-jerk
            segment peaks at 1.875 times its mean speed).
        climb_mps, land_mps: mean vertical speeds, m/s.
        hover_after_takeoff_s: hover time at the takeoff height, s.
    """

    setpoints: tuple[Setpoint, ...] = ()
    takeoff_alt_m: float = 5.0
    spool_s: float = 1.0
    cruise_mps: float = 2.0
    climb_mps: float = 1.0
    land_mps: float = 0.5
    hover_after_takeoff_s: float = 1.0

    def __post_init__(self) -> None:
        check(self.takeoff_alt_m > 0.5, "takeoff_alt_m", "must be > 0.5")
        check(self.spool_s >= 0.0, "spool_s", "must be >= 0")
        for name in ("cruise_mps", "climb_mps", "land_mps"):
            check(getattr(self, name) > 0.0, name, "must be > 0")

    @classmethod
    def square(cls, side_m: float = 5.0, alt_m: float = 5.0, hold_s: float = 1.0) -> FlightPlan:
        """Take off, fly a square of side_m (north, east, south, west) at alt_m, land."""
        d = -alt_m
        corners = ((side_m, 0.0, d), (side_m, side_m, d), (0.0, side_m, d), (0.0, 0.0, d))
        return cls(setpoints=tuple(Setpoint(c, 0.0, hold_s) for c in corners), takeoff_alt_m=alt_m)

    @classmethod
    def hover(cls, alt_m: float = 5.0, hold_s: float = 10.0) -> FlightPlan:
        """Take off, hover at alt_m for hold_s, land."""
        return cls(setpoints=(Setpoint((0.0, 0.0, -alt_m), 0.0, hold_s),), takeoff_alt_m=alt_m)


@dataclass(frozen=True, slots=True)
class Reference:
    """The trajectory at one instant: position, velocity, acceleration NED and yaw."""

    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    acc_ned_mps2: np.ndarray
    yaw_rad: float
    phase: str


@dataclass(frozen=True, slots=True)
class _Segment:
    t0_s: float
    duration_s: float
    start: np.ndarray
    end: np.ndarray
    yaw0_rad: float
    yaw1_rad: float
    phase: str
    constant_speed: bool = False


def _min_jerk(tau: float) -> tuple[float, float, float]:
    """Minimum-jerk blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives."""
    tau = min(max(tau, 0.0), 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


class Trajectory:
    """Minimum-jerk segments between the plan's points, each followed by a hold."""

    def __init__(self, plan: FlightPlan, start_ned_m: np.ndarray, start_yaw_rad: float = 0.0) -> None:
        self.plan = plan
        segs: list[_Segment] = []
        t = plan.spool_s
        here = np.array(start_ned_m, float)
        yaw = start_yaw_rad

        def move(to: np.ndarray, to_yaw: float, speed: float, hold: float, phase: str, constant: bool = False) -> None:
            nonlocal t, here, yaw
            dist = float(np.linalg.norm(to - here))
            duration = max(dist / speed, 1.0)
            segs.append(_Segment(t, duration, here, to, yaw, to_yaw, phase, constant))
            t += duration
            if hold > 0.0:
                segs.append(_Segment(t, hold, to, to, to_yaw, to_yaw, phase))
                t += hold
            here, yaw = to, to_yaw

        above = here + np.array([0.0, 0.0, -plan.takeoff_alt_m])
        move(above, yaw, plan.climb_mps, plan.hover_after_takeoff_s, "takeoff")
        for sp in plan.setpoints:
            move(np.array(sp.pos_ned_m, float), math.radians(sp.yaw_deg), plan.cruise_mps, sp.hold_s, "mission")
        home_above = np.array([start_ned_m[0], start_ned_m[1], here[2]])
        if np.linalg.norm(home_above - here) > 0.1:
            move(home_above, yaw, plan.cruise_mps, 1.0, "return")
        # Descend at constant speed towards a point below the ground, as an autopilot's
        # land mode does; touchdown (not the reference) ends the flight.
        below = np.array([start_ned_m[0], start_ned_m[1], LAND_BELOW_GROUND_M])
        move(below, yaw, plan.land_mps, 0.0, "land", constant=True)
        self.segments = segs
        self.t_land_s = t

    def at(self, t_s: float) -> Reference:
        """The reference at t_s (held at the final point after the last segment)."""
        if t_s < self.plan.spool_s:
            s0 = self.segments[0]
            z = np.zeros(3)
            return Reference(s0.start, z, z, s0.yaw0_rad, "spool_up")
        seg = self.segments[-1]
        for s in self.segments:
            if t_s < s.t0_s + s.duration_s:
                seg = s
                break
        tau = (t_s - seg.t0_s) / seg.duration_s
        b, db, ddb = (min(max(tau, 0.0), 1.0), 1.0, 0.0) if seg.constant_speed else _min_jerk(tau)
        delta = seg.end - seg.start
        dyaw = math.remainder(seg.yaw1_rad - seg.yaw0_rad, 2.0 * math.pi)
        return Reference(
            seg.start + b * delta,
            db / seg.duration_s * delta,
            ddb / seg.duration_s**2 * delta,
            seg.yaw0_rad + b * dyaw,
            seg.phase,
        )


@dataclass(frozen=True, slots=True)
class Gains:
    """Geometric controller gains (per unit mass / inertia: natural frequencies squared and 2 zeta w_n)."""

    pos_per_s2: tuple[float, float, float] = (4.0, 4.0, 6.0)
    vel_per_s: tuple[float, float, float] = (4.0, 4.0, 5.0)
    att_per_s2: tuple[float, float, float] = (64.0, 64.0, 16.0)
    rate_per_s: tuple[float, float, float] = (14.0, 14.0, 7.0)
    max_tilt_deg: float = 35.0


class ScriptedFlyer:
    """Truth-fed geometric controller following a `Trajectory`."""

    def __init__(self, airframe: Airframe, plan: FlightPlan, start: TruthState, gains: Gains | None = None) -> None:
        self.airframe = airframe
        q = start.q_wxyz
        yaw0 = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        self.trajectory = Trajectory(plan, start.pos_ned_m, yaw0)
        self.gains = gains if gains is not None else Gains()
        self.phase = "spool_up"
        self._touchdown_s: float | None = None
        a = airframe.motor_offset_m
        k = airframe.yaw_moment_ratio_m
        # Rows: T, tau_x, tau_y, tau_z as functions of the four thrusts (section 6.3).
        mix = np.array([[1, 1, 1, 1], [-a, a, a, -a], [a, -a, a, -a], [k, k, -k, -k]], float)
        self._unmix = np.linalg.inv(mix)

    def command(self, truth: TruthState) -> np.ndarray:
        """Rotor-speed command for the current truth, rad/s (4,)."""
        af = self.airframe
        ref = self.trajectory.at(truth.t_s)
        spool_up = ref.phase == "spool_up"
        if ref.phase == "land" and truth.on_ground and self._touchdown_s is None:
            self._touchdown_s = truth.t_s
        if self._touchdown_s is not None:
            self.phase = "landed"
            return np.zeros(4)
        self.phase = ref.phase
        m, g = af.mass_kg, af.gravity_mps2
        if spool_up:
            # Ramp the rotors to half hover thrust on the ground, attitude held level.
            frac = 0.5 * min(truth.t_s / max(self.trajectory.plan.spool_s, 1e-6), 1.0)
            return np.full(4, af.hover_omega_rad_s * math.sqrt(frac))
        gn = self.gains
        e_p = ref.pos_ned_m - truth.pos_ned_m
        e_v = ref.vel_ned_mps - truth.vel_ned_mps
        a_des = ref.acc_ned_mps2 + np.multiply(gn.pos_per_s2, e_p) + np.multiply(gn.vel_per_s, e_v)
        f_des = m * (a_des - np.array([0.0, 0.0, g]))
        # Limit the tilt: keep the vertical part, scale the horizontal part.
        max_h = -f_des[2] * math.tan(math.radians(gn.max_tilt_deg))
        h = math.hypot(f_des[0], f_des[1])
        if f_des[2] < 0 and h > max_h:
            f_des[:2] *= max_h / h
        rot = _dcm(truth.q_wxyz)
        thrust = max(float(-f_des @ rot[:, 2]), 0.0)
        b3 = -f_des / max(np.linalg.norm(f_des), 1e-6)
        b1c = np.array([math.cos(ref.yaw_rad), math.sin(ref.yaw_rad), 0.0])
        b2 = cross3(b3, b1c)
        b2 /= max(np.linalg.norm(b2), 1e-9)
        b1 = cross3(b2, b3)
        rot_des = np.column_stack([b1, b2, b3])
        e_mat = rot_des.T @ rot - rot.T @ rot_des
        e_r = 0.5 * np.array([e_mat[2, 1], e_mat[0, 2], e_mat[1, 0]])
        omega = truth.omega_body_rad_s
        inertia = np.asarray(af.inertia_kg_m2)
        tau = inertia * (-np.multiply(gn.att_per_s2, e_r) - np.multiply(gn.rate_per_s, omega))
        tau += cross3(omega, inertia * omega)
        thrusts = self._unmix @ np.array([thrust, tau[0], tau[1], tau[2]])
        thrusts = np.clip(thrusts, 0.0, af.max_thrust_per_motor_n)
        return np.sqrt(thrusts / af.thrust_coeff_n_per_rad2_s2)


def _dcm(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass
class ScriptedRun:
    """What a scripted flight produced.

    Attributes:
        samples: every sensor sample, in arrival order.
        truth: the truth after each control tick.
        phases: the flyer's phase at each tick.
    """

    samples: list[Sample] = field(default_factory=list)
    truth: list[TruthState] = field(default_factory=list)
    phases: list[str] = field(default_factory=list)


def fly_scripted(
    world: World,
    plan: FlightPlan,
    t_end_s: float,
    control_period_s: float = 0.004,
    on_tick: Callable[[TruthState, list[Sample], str], None] | None = None,
    keep: bool = True,
) -> ScriptedRun:
    """Fly ``plan`` in ``world`` until t_end_s (or until landed), the command held per tick.

    Args:
        world: the world, at its start.
        plan: the flight plan.
        t_end_s: stop time, s.
        control_period_s: control tick, s (250 Hz by default).
        on_tick: called after each tick with (truth, new samples, phase).
        keep: keep samples and truth in the returned record.

    Returns:
        The record of the flight (empty lists when keep is False).
    """
    flyer = ScriptedFlyer(world.airframe, plan, world.truth)
    run = ScriptedRun()
    truth = world.truth
    n_ticks = int(round((t_end_s - world.t_s) / control_period_s))
    t0 = world.t_s
    for i in range(1, n_ticks + 1):
        cmd = flyer.command(truth)
        new = world.advance(t0 + i * control_period_s, cmd)
        truth = world.truth
        if keep:
            run.samples.extend(new)
            run.truth.append(truth)
            run.phases.append(flyer.phase)
        if on_tick is not None:
            on_tick(truth, new, flyer.phase)
        if flyer.phase == "landed" and truth.on_ground:
            break
    return run
