"""Every estimator a vehicle carries, each on its own: the autopilot's and a companion computer's.

A vehicle can fly with two navigation filters: the autopilot's EKF (component 1) and a
companion computer's (``vehicle-sim companion`` sends ODOMETRY, ESTIMATOR_STATUS and the
per-source NAMED_VALUE_FLOATs from MAV_COMP_ID_ONBOARD_COMPUTER, 191). The telemetry
store keeps their messages per (system, component) and decodes each into an
`EstimateState`; `difference` says how far two of them disagree (horizontal, vertical,
attitude), which the health grading turns into a finding beyond `HealthConfig`'s
thresholds. Attitudes are compared as quaternions (the angle of the rotation between
them), whatever message carried them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

#: Messages kept per component: one estimator's attitude, position, health and per-source values.
ESTIMATE_MESSAGES = frozenset({
    "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ODOMETRY", "ESTIMATOR_STATUS", "NAMED_VALUE_FLOAT",
    "GLOBAL_POSITION_INT",
})  # fmt: skip
#: Messages that make a component an estimator (per-source values or a global position alone do not).
ESTIMATOR_MESSAGES = frozenset({"ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ODOMETRY", "ESTIMATOR_STATUS"})
MAV_COMP_ID_AUTOPILOT1 = 1
MAV_COMP_ID_ONBOARD_COMPUTER = 191
#: MAV_COMP_ID_ONBOARD_COMPUTER2..4.
_MORE_COMPANIONS = {192: 2, 193: 3, 194: 4}
#: ODOMETRY.frame_id whose position is comparable with LOCAL_POSITION_NED (MAV_FRAME_LOCAL_NED).
MAV_FRAME_LOCAL_NED = 1


def component_name(component: int) -> str:
    """``"autopilot"``, ``"companion"`` (191; ``"companion 2"`` for 192 ...) or ``"component N"``."""
    if component == MAV_COMP_ID_AUTOPILOT1:
        return "autopilot"
    if component == MAV_COMP_ID_ONBOARD_COMPUTER:
        return "companion"
    if component in _MORE_COMPANIONS:
        return f"companion {_MORE_COMPANIONS[component]}"
    return f"component {component}"


@dataclass(frozen=True)
class EstimateState:
    """One estimator's latest attitude, local position and health, SI units, None = not received.

    Attributes:
        component: MAVLink component id. name: `component_name` of it.
        q_wxyz: attitude, body FRD -> NED, from the newest of ATTITUDE_QUATERNION, ODOMETRY, ATTITUDE.
        roll_rad, pitch_rad, yaw_rad: the same attitude as Euler angles (ZYX).
        attitude_t_s: arrival time of that attitude (link clock), s.
        pos_ned_m: local position about the autopilot's origin, from the newest of LOCAL_POSITION_NED
            and ODOMETRY in MAV_FRAME_LOCAL_NED, m. position_t_s: its arrival time, s.
        status: its ESTIMATOR_STATUS (an `EstimatorState`), None before one.
        named_values: its latest NAMED_VALUE_FLOATs (per-source ``<src>_tr`` etc.).
    """

    component: int
    name: str
    q_wxyz: tuple[float, float, float, float] | None
    roll_rad: float | None
    pitch_rad: float | None
    yaw_rad: float | None
    attitude_t_s: float | None
    pos_ned_m: tuple[float, float, float] | None
    position_t_s: float | None
    status: object | None
    named_values: MappingProxyType


@dataclass(frozen=True)
class EstimateDifference:
    """How far one estimator is from the reference (the autopilot's), NaN where either lacks the value.

    Attributes:
        component, name: the estimator compared. reference: the component it is compared with.
        horizontal_m, vertical_m: position difference, m (horizontal distance, |down difference|).
        attitude_deg: angle of the rotation between the two attitudes, deg.
    """

    component: int
    name: str
    reference: int
    horizontal_m: float
    vertical_m: float
    attitude_deg: float


def difference(a: EstimateState, ref: EstimateState, now_s: float, stale_s: float) -> EstimateDifference:
    """`a` against `ref`, each value only from parts of both younger than `stale_s` at `now_s`."""

    def fresh(t_s: float | None) -> bool:
        return t_s is not None and now_s - t_s <= stale_s

    h = v = att = math.nan
    if a.pos_ned_m is not None and ref.pos_ned_m is not None and fresh(a.position_t_s) and fresh(ref.position_t_s):
        h = math.hypot(a.pos_ned_m[0] - ref.pos_ned_m[0], a.pos_ned_m[1] - ref.pos_ned_m[1])
        v = abs(a.pos_ned_m[2] - ref.pos_ned_m[2])
    if a.q_wxyz is not None and ref.q_wxyz is not None and fresh(a.attitude_t_s) and fresh(ref.attitude_t_s):
        att = rotation_angle_deg(a.q_wxyz, ref.q_wxyz)
    return EstimateDifference(a.component, a.name, ref.component, h, v, att)


def rotation_angle_deg(q1: tuple[float, ...], q2: tuple[float, ...]) -> float:
    """Angle of the rotation taking unit quaternion `q1` to `q2`, deg (0..180)."""
    dot = abs(sum(x * y for x, y in zip(q1, q2)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


def unit_quaternion(q: tuple[float, ...]) -> tuple[float, float, float, float] | None:
    """`q` (w, x, y, z) normalised; None when it is not finite or has no length."""
    if len(q) != 4 or not all(map(math.isfinite, q)):
        return None
    n = math.sqrt(sum(x * x for x in q))
    if n < 1e-6:
        return None
    w, x, y, z = (c / n for c in q)
    return (w, x, y, z)


def quaternion_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles as a unit quaternion (w, x, y, z)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_from_quaternion(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) rad, ZYX, of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw
