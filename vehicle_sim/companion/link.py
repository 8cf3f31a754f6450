"""The companion's side of the autopilot link, sans-IO: who the autopilot is, what to ask it for.

The companion heartbeats as component 191 (MAV_COMP_ID_ONBOARD_COMPUTER, type
MAV_TYPE_ONBOARD_CONTROLLER) of the autopilot's system id, once it has heard
the autopilot's heartbeat, and asks for every stream it needs with
MAV_CMD_SET_MESSAGE_INTERVAL (`STREAMS`): at once, again `RETRY_S` later for
any still missing, and all again after a reconnect (the autopilot silent for
`LOST_AFTER_S`) or a reboot. With no HIGHRES_IMU after `IMU_FALLBACK_S`
(older ArduPilot) it asks for SCALED_IMU and RAW_IMU instead. TIMESYNC probes
go out once a second and the autopilot's own probes are answered.
"""

from __future__ import annotations

from vehicle_sim.companion.clock import TimeSync
from vehicle_sim.mavlink.wire import Encoder, Message, mav

MAV_COMP_ID_ONBOARD_COMPUTER = 191
#: Our system id until the autopilot's heartbeat says its own (PX4's and ArduPilot's default).
PROVISIONAL_SYSTEM_ID = 1
#: Streams asked for, message name -> rate, Hz (HIGHRES_IMU: as fast as it grants, >= 100 asked).
STREAMS: dict[str, float] = {
    "HIGHRES_IMU": 250.0, "GPS_RAW_INT": 50.0, "GPS2_RAW": 50.0, "GPS_GLOBAL_ORIGIN": 1.0, "HOME_POSITION": 1.0,
    "SCALED_PRESSURE": 25.0, "OPTICAL_FLOW_RAD": 25.0, "DISTANCE_SENSOR": 25.0,
    "ATTITUDE_QUATERNION": 30.0, "LOCAL_POSITION_NED": 30.0, "ESTIMATOR_STATUS": 5.0,
}
IMU_FALLBACK: dict[str, float] = {"SCALED_IMU": 250.0, "RAW_IMU": 250.0}
RETRY_S = 3.0
#: Rounds of re-requests for streams still missing, per connection.
MAX_RETRIES = 3
LOST_AFTER_S = 3.0
IMU_FALLBACK_S = 5.0
_NOT_AUTOPILOTS = {mav.MAV_TYPE_GCS, mav.MAV_TYPE_ONBOARD_CONTROLLER}


def _msg_id(name: str) -> int:
    return getattr(mav, f"MAVLINK_MSG_ID_{name}")


class AutopilotLink:
    """State of the link to one autopilot; `on_message` and `due` return messages to send it."""

    def __init__(self) -> None:
        self.system_id: int | None = None
        self.encoder = Encoder(PROVISIONAL_SYSTEM_ID, MAV_COMP_ID_ONBOARD_COMPUTER)
        self.timesync = TimeSync()
        self.events: list[str] = []
        self.connects = 0
        self._heard_s: float | None = None
        self._seen: set[str] = set()
        self._requested_s: float | None = None
        self._since_s: float | None = None  # when the current round of requests began
        self._fallback = False
        self._retries = 0
        self._next_hb_s = 0.0
        self._next_sync_s = 0.0

    def is_autopilot(self, msg: Message) -> bool:
        """True for a message from the autopilot itself (its system, component 1)."""
        return msg.get_srcSystem() == self.system_id and msg.get_srcComponent() == 1

    def on_message(self, msg: Message, now_s: float) -> list[Message]:
        """Take any message from the autopilot's link; return what to answer."""
        mtype = msg.get_type()
        if self.system_id is None:
            if mtype == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type not in _NOT_AUTOPILOTS:
                self.system_id = msg.get_srcSystem()
                self.encoder = Encoder(self.system_id, MAV_COMP_ID_ONBOARD_COMPUTER)
                self.events.append(f"autopilot: system {self.system_id} (autopilot type {msg.autopilot})")
            else:
                return []
        if not self.is_autopilot(msg):
            return []
        out: list[Message] = []
        if self._heard_s is None or now_s - self._heard_s > LOST_AFTER_S:
            if self._heard_s is not None:
                self.events.append(f"autopilot: heard again after {now_s - self._heard_s:.1f} s: streams re-requested")
            self.connects += 1
            self.restart_requests(now_s)
        self._heard_s = now_s
        self._seen.add(mtype)
        if mtype == "TIMESYNC":
            answer = self.timesync.on_timesync(msg.tc1, msg.ts1, now_s)
            if answer is not None:
                out.append(mav.MAVLink_timesync_message(*answer))
        return out

    def restart_requests(self, now_s: float) -> None:
        """Ask for every stream again (after a reconnect or a reboot)."""
        self._seen.clear()
        self._requested_s = None
        self._since_s = now_s
        self._fallback = False
        self._retries = 0

    def due(self, now_s: float) -> list[Message]:
        """Heartbeat, TIMESYNC probe and stream requests due now.

        Before the autopilot is heard the heartbeat goes out as system
        `PROVISIONAL_SYSTEM_ID`: a udpout link must speak first to be answered.
        """
        out: list[Message] = []
        if now_s >= self._next_hb_s:
            self._next_hb_s = now_s + 1.0
            out.append(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID,
                                                     0, 0, mav.MAV_STATE_ACTIVE, 3))
        if self.system_id is None:
            return out
        if now_s >= self._next_sync_s:
            self._next_sync_s = now_s + 1.0
            out.append(mav.MAVLink_timesync_message(*self.timesync.request(now_s)))
        if self._requested_s is None or now_s - self._requested_s >= RETRY_S:
            wanted = dict(STREAMS)
            if not self._fallback and self._since_s is not None and now_s - self._since_s >= IMU_FALLBACK_S \
                    and "HIGHRES_IMU" not in self._seen:
                self._fallback = True
                self.events.append("autopilot: no HIGHRES_IMU: asking for SCALED_IMU / RAW_IMU")
            if self._fallback:
                wanted.update(IMU_FALLBACK)
            missing = [name for name in wanted if name not in self._seen]
            first = self._requested_s is None
            if first or (missing and self._retries < MAX_RETRIES):
                self._retries += 0 if first else 1
                out += [self.interval_request(name, wanted[name]) for name in
                        (wanted if first else missing)]
            self._requested_s = now_s
        return out

    def interval_request(self, name: str, rate_hz: float) -> Message:
        """MAV_CMD_SET_MESSAGE_INTERVAL for one message."""
        return mav.MAVLink_command_long_message(
            self.system_id, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, _msg_id(name), 1e6 / rate_hz, 0, 0, 0, 0, 0)

    def pack(self, msg: Message) -> bytes:
        """Wire bytes of one of our messages."""
        return self.encoder.pack(msg)
