"""Telemetry streams: PX4-like default rates per link, SET_MESSAGE_INTERVAL overrides.

MAVSDK never asks for telemetry streams, so each link streams by default as
PX4's ``configure_streams_to_default`` does: NORMAL rates on the ground-station
link, ONBOARD rates on the API link. Deviations from PX4 are deliberate and
listed in the README: ESTIMATOR_STATUS and the per-source NAMED_VALUE_FLOAT set
at 5 Hz on both links (the ground station's health screen), and ONBOARD
ATTITUDE at 50 Hz rather than 100 (a Python loop on a shared machine).
Timers run on the wall clock a peer sees.
"""

from __future__ import annotations

import enum

from vehicle_sim.mavlink.telemetry import BUILDERS
from vehicle_sim.mavlink.wire import mav

#: Fastest interval a peer may ask for, s (100 Hz).
MIN_INTERVAL_S = 0.01


class LinkKind(enum.Enum):
    """Which default stream set a link gets (PX4 mode NORMAL or ONBOARD)."""

    GCS = "gcs"
    API = "api"


_M = mav
DEFAULT_RATES_HZ: dict[LinkKind, dict[int, float]] = {
    LinkKind.GCS: {
        _M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
        _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
        _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
        _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
        _M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
        _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
        _M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
        _M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
        _M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
        _M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
        _M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 5.0,
        _M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0,
        _M.MAVLINK_MSG_ID_SCALED_PRESSURE: 1.0,
        _M.MAVLINK_MSG_ID_OPTICAL_FLOW_RAD: 1.0,
        _M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 0.5,
        _M.MAVLINK_MSG_ID_VIBRATION: 0.1,
    },
    LinkKind.API: {
        _M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
        _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
        _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
        _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
        _M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
        _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
        _M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
        _M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
        _M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
        _M.MAVLINK_MSG_ID_VFR_HUD: 10.0,
        _M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 5.0,
        _M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0,
        _M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0,
        _M.MAVLINK_MSG_ID_SCALED_PRESSURE: 1.0,
        _M.MAVLINK_MSG_ID_OPTICAL_FLOW_RAD: 10.0,
        _M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 10.0,
        _M.MAVLINK_MSG_ID_VIBRATION: 0.5,
    },
}


class StreamScheduler:
    """Which stream messages are due on one link.

    Args:
        kind: the link's default stream set.
    """

    def __init__(self, kind: LinkKind) -> None:
        self._defaults = {
            msg_id: 1.0 / hz for msg_id, hz in DEFAULT_RATES_HZ[kind].items()
        }
        self._interval_s: dict[int, float] = dict(self._defaults)
        self._next_s: dict[int, float] = {}

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """Apply SET_MESSAGE_INTERVAL.

        Args:
            msg_id: message id.
            interval_us: > 0 period, 0 default rate, -1 stop.
            now_s: wall clock, s.

        Returns:
            False if the message is not a stream we can send (nothing changes).
        """
        if msg_id not in BUILDERS:
            return False
        if interval_us == 0:
            default = self._defaults.get(msg_id)
            if default is None:
                self._interval_s.pop(msg_id, None)
            else:
                self._interval_s[msg_id] = default
        elif interval_us < 0:
            self._interval_s.pop(msg_id, None)
        else:
            self._interval_s[msg_id] = max(interval_us * 1e-6, MIN_INTERVAL_S)
        self._next_s[msg_id] = now_s
        return True

    def interval_us(self, msg_id: int) -> int:
        """MESSAGE_INTERVAL value: period in us, -1 when not streamed, 0 if unknown."""
        if msg_id not in BUILDERS:
            return 0
        interval = self._interval_s.get(msg_id)
        return -1 if interval is None else int(round(interval * 1e6))

    def again(self, msg_id: int, now_s: float) -> None:
        """A due message that had nothing new to say: due again at the next call (PX4 retries each loop)."""
        if msg_id in self._interval_s:
            self._next_s[msg_id] = now_s

    def due(self, now_s: float) -> list[int]:
        """Message ids whose period elapsed; each is then scheduled one period on."""
        out = []
        for msg_id, interval in self._interval_s.items():
            next_s = self._next_s.get(msg_id)
            if next_s is None or now_s >= next_s:
                out.append(msg_id)
                # Keep the phase, but never try to catch up after a stall.
                nxt = (next_s if next_s is not None else now_s) + interval
                self._next_s[msg_id] = nxt if nxt > now_s else now_s + interval
        return out
