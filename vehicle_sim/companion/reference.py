"""The autopilot's own view: its local origin and its estimate (the ``ap_`` CSV columns).

ODOMETRY is about the autopilot's local origin, so it compares directly with
LOCAL_POSITION_NED and the autopilot can fuse it: GPS_GLOBAL_ORIGIN where the
autopilot sends it (PX4 does), else HOME_POSITION less home's own local position.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim import geodesy

#: The ``ap_`` columns, in CSV order.
AP_COLUMNS = (
    "ap_q_w", "ap_q_x", "ap_q_y", "ap_q_z", "ap_n_m", "ap_e_m", "ap_d_m", "ap_vn_mps", "ap_ve_mps", "ap_vd_mps",
    "ap_flags", "ap_pos_horiz_accuracy_m", "ap_pos_vert_accuracy_m",
)

#: Messages of the autopilot's estimate (time-stamped: a late one is dropped) and of its origin.
ESTIMATE_TYPES = frozenset({"ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ESTIMATOR_STATUS"})
ORIGIN_TYPES = frozenset({"GPS_GLOBAL_ORIGIN", "HOME_POSITION"})


class AutopilotView:
    """Latest ATTITUDE_QUATERNION, LOCAL_POSITION_NED, ESTIMATOR_STATUS and origin of one autopilot."""

    def __init__(self) -> None:
        self.values = np.full(len(AP_COLUMNS), np.nan)
        self.origin: geodesy.Home | None = None
        self._origin_is_global = False

    def handle(self, mtype: str, msg) -> bool:
        """Take one message; True if it was one of the autopilot's views."""
        v = self.values
        if mtype == "ATTITUDE_QUATERNION":
            v[0:4] = (msg.q1, msg.q2, msg.q3, msg.q4)
        elif mtype == "LOCAL_POSITION_NED":
            v[4:10] = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
        elif mtype == "ESTIMATOR_STATUS":
            v[10:13] = (msg.flags, msg.pos_horiz_accuracy, msg.pos_vert_accuracy)
        elif mtype == "GPS_GLOBAL_ORIGIN":
            self._set_origin(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3, None)
            self._origin_is_global = self.origin is not None
        elif mtype == "HOME_POSITION":
            if not self._origin_is_global:
                self._set_origin(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3,
                                 np.array([msg.x, msg.y, msg.z], dtype=float))
        else:
            return False
        return True

    def _set_origin(self, lat: float, lon: float, alt: float, home_ned_m: np.ndarray | None) -> None:
        if not (abs(lat) <= 90.0 and abs(lon) <= 180.0 and math.isfinite(alt)) or (lat == 0.0 and lon == 0.0):
            return
        home = geodesy.Home(lat, lon, alt)
        if home_ned_m is not None and np.all(np.isfinite(home_ned_m)):
            lat, lon, alt = geodesy.ned_to_geodetic(-home_ned_m, home)
            home = geodesy.Home(float(lat), float(lon), float(alt))
        self.origin = home

    def reset(self) -> None:
        """Forget everything (the autopilot rebooted: its origin may change)."""
        self.__init__()
