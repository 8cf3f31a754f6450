"""A companion's ODOMETRY -> the pose the flight computer can fly on (``--nav external``).

Accepted as PX4 takes external vision for a local NED frame: pose in
MAV_FRAME_LOCAL_NED (about our GPS_GLOBAL_ORIGIN), velocity in the child frame
MAV_FRAME_BODY_FRD (rotated to NED with the pose's attitude) or in
MAV_FRAME_LOCAL_NED. Anything else, a quality of -1 (the sender says it
failed), a non-finite field or a quaternion far from unit length is refused
with the reason: a wire field never reaches the controllers unchecked.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.autopilot.nav_source import ExternalPose
from vehicle_sim.mavlink.wire import Message, mav
from vehicle_sim.nav.ins import quat_to_dcm

#: Upper-triangle (row-major 6x6) indices of the x, y and z variances in ``pose_covariance``.
_VAR_N, _VAR_E, _VAR_D = 0, 6, 11
_VELOCITY_FRAMES = (mav.MAV_FRAME_BODY_FRD, mav.MAV_FRAME_LOCAL_NED)


def external_pose(msg: Message) -> tuple[ExternalPose | None, str]:
    """(the pose, "") of an ODOMETRY, or (None, why it cannot be flown on)."""
    if msg.frame_id != mav.MAV_FRAME_LOCAL_NED or msg.child_frame_id not in _VELOCITY_FRAMES:
        return None, f"frames {msg.frame_id}/{msg.child_frame_id}, not LOCAL_NED/BODY_FRD"
    if msg.quality < 0:
        return None, "quality -1 (the sender's estimate failed)"
    pos = np.array((msg.x, msg.y, msg.z), dtype=float)
    vel = np.array((msg.vx, msg.vy, msg.vz), dtype=float)
    q = np.array(msg.q, dtype=float)
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(q))):
        return None, "a non-finite position, velocity or attitude"
    q_norm = math.sqrt(float(q @ q))
    if abs(q_norm - 1.0) > 0.01:
        return None, f"quaternion norm {q_norm:.3f}"
    q /= q_norm
    if msg.child_frame_id == mav.MAV_FRAME_BODY_FRD:
        R = np.empty((3, 3))
        quat_to_dcm(q, R)  # body FRD -> NED
        vel = R @ vel
    cov = msg.pose_covariance
    h_acc = math.sqrt(max(cov[_VAR_N], cov[_VAR_E])) if cov[_VAR_N] >= 0 and cov[_VAR_E] >= 0 else math.nan
    v_acc = math.sqrt(cov[_VAR_D]) if cov[_VAR_D] >= 0 else math.nan  # NaN (unknown) fails both tests
    for a in (pos, vel, q):
        a.setflags(write=False)
    return ExternalPose(pos, vel, q, h_acc, v_acc), ""
