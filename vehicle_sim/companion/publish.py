"""The companion's estimate as MAVLink: ODOMETRY, ESTIMATOR_STATUS and the per-source NAMED_VALUE_FLOATs.

ODOMETRY is what PX4 fuses as external vision (``EKF2_EV_CTRL``) and ArduPilot
as visual odometry (``VISO_TYPE`` MAVLink): pose in MAV_FRAME_LOCAL_NED about
the autopilot's own origin, velocity in the child frame MAV_FRAME_BODY_FRD,
covariances from the filter (the upper triangles PX4 reads), the filter's
restart count as ``reset_counter``. It is sent only while the filter says its
attitude, velocity and position are all valid and the autopilot's origin is
known; otherwise nothing, and the autopilot's own vision timeout takes over.
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.mavlink import health_wire
from vehicle_sim.mavlink.wire import Message, mav
from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import quat_to_dcm

#: Index pairs of a 6x6 matrix's upper triangle, row-major (MAVLink's URT layout).
_URT = np.triu_indices(6)


def odometry(pipeline, time_usec: int) -> Message | None:
    """ODOMETRY of the current estimate, or None when it is not fit to fly on."""
    p = pipeline
    if not p.aligned:
        return None
    s = p.est.solution()
    offset = p.position_offset_m()
    if offset is None or not s.healthy:
        return None
    pos = s.pos_ned_m + offset
    R = np.empty((3, 3))
    quat_to_dcm(np.asarray(s.q_wxyz, dtype=float), R)  # body FRD -> NED
    vel_body = R.T @ s.vel_ned_mps
    rates = p.conv.last_gyro_rad_s - s.gyro_bias_rad_s
    P = p.est.covariance()
    pose = np.zeros((6, 6))
    pose[:3, :3] = P[st.E_POS, st.E_POS]
    pose[3:, 3:] = P[st.E_ATT, st.E_ATT]
    twist = np.zeros((6, 6))
    twist[:3, :3] = R.T @ P[st.E_VEL, st.E_VEL] @ R
    twist[3:, 3:] = P[st.E_BG, st.E_BG]
    return mav.MAVLink_odometry_message(
        time_usec, mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, *pos, list(s.q_wxyz), *vel_body, *rates,
        pose[_URT].tolist(), twist[_URT].tolist(), p.restarts % 256, mav.MAV_ESTIMATOR_TYPE_VIO, 100,
    )  # fmt: skip


def health(pipeline, time_usec: int) -> list[Message]:
    """ESTIMATOR_STATUS and the NAMED_VALUE_FLOATs the ground station's health screen reads."""
    p = pipeline
    if p.est is None:
        return []
    h = p.est.status()
    return [health_wire.estimator_status(h, time_usec), *health_wire.named_value_floats(h, time_usec // 1000)]
