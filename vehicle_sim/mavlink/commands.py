"""Command microservice: COMMAND_LONG / COMMAND_INT -> action -> one COMMAND_ACK.

Every handler is idempotent (MAVSDK retransmits with ``confirmation`` 0) and
treats NaN params as unset, as MAVSDK sends them for PX4; no cast can raise.
A command with an infinite param, and a takeoff, reposition or speed change
the vehicle cannot fly (below the ground, over the ceiling, farther than
MIS_DIST_1WP, faster than the airframe), is DENIED with a STATUSTEXT saying why.
Mode changes follow PX4's commander: DO_SET_MODE with PX4 main/sub modes,
refusals as TEMPORARILY_REJECTED with the reason in a STATUSTEXT, and
unknown commands UNSUPPORTED.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from vehicle_sim.autopilot.feasibility import altitude_problem, distance_problem
from vehicle_sim.autopilot.mission import SPEED_DEFAULT, SPEED_NO_CHANGE, speed_limit_mps
from vehicle_sim.mavlink.mission import MissionService, flight_limits
from vehicle_sim.mavlink.px4_modes import Px4Mode, mode_from_set_mode
from vehicle_sim.mavlink.routing import Out, Sender, reply
from vehicle_sim.mavlink.statustext import StatusTextService
from vehicle_sim.mavlink.streams import StreamScheduler
from vehicle_sim.autopilot.status import CommandResult
from vehicle_sim.mavlink.vehicle import Vehicle
from vehicle_sim.mavlink.wire import Message, mav

#: PX4's magic value in COMPONENT_ARM_DISARM param 2 that forces arm/disarm.
FORCE_MAGIC = 21196
_ACCEPTED = mav.MAV_RESULT_ACCEPTED
_TEMP_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
_DENIED = mav.MAV_RESULT_DENIED
_UNSUPPORTED = mav.MAV_RESULT_UNSUPPORTED
_FAILED = mav.MAV_RESULT_FAILED
_RELATIVE_FRAMES = frozenset({3, 6})
_GLOBAL_FRAMES = frozenset({0, 5, 3, 6})


@dataclass(frozen=True, slots=True)
class Command:
    """A command from COMMAND_LONG or COMMAND_INT, params as floats.

    Attributes:
        command: MAV_CMD.
        p: params 1-7; for COMMAND_INT p[4]/p[5] are x/y converted to degrees.
        frame: MAV_FRAME (COMMAND_INT), -1 for COMMAND_LONG.
    """

    command: int
    p: tuple[float, float, float, float, float, float, float]
    frame: int

    @classmethod
    def from_message(cls, msg: Message) -> Command:
        """Normalise COMMAND_LONG / COMMAND_INT."""
        if msg.get_type() == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
            return cls(msg.command, p, msg.frame)
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        return cls(msg.command, p, -1)


def _finite_int(value: float) -> int | None:
    if not math.isfinite(value) or abs(value) >= 2**31:
        return None
    return int(round(value))


Handler = Callable[[Command, Sender, float], tuple[int, list[Out]]]


class CommandService:
    """Dispatches commands to the vehicle and the other microservices.

    Args:
        vehicle: the flight computer.
        mission: the mission service (DO_SET_MISSION_CURRENT).
        text: shared STATUSTEXT builder.
        schedulers: stream scheduler per link (SET/GET_MESSAGE_INTERVAL).
        one_shot: message id -> messages to send once (REQUEST_MESSAGE), or None
            when the id cannot be sent now.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        mission: MissionService,
        text: StatusTextService,
        schedulers: dict[int, StreamScheduler],
        one_shot: Callable[[int], list[Message] | None],
    ) -> None:
        self._vehicle = vehicle
        self._mission = mission
        self._text = text
        self._schedulers = schedulers
        self._one_shot = one_shot
        self._handlers: dict[int, Handler] = {
            mav.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            mav.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            mav.MAV_CMD_NAV_LAND: lambda c, s, t: self._mode(Px4Mode.AUTO_LAND),
            mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c, s, t: self._mode(Px4Mode.AUTO_RTL),
            mav.MAV_CMD_DO_SET_MODE: self._set_mode,
            mav.MAV_CMD_MISSION_START: self._mission_start,
            mav.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            mav.MAV_CMD_DO_REPOSITION: self._reposition,
            mav.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            mav.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._request_capabilities,
            mav.MAV_CMD_GET_HOME_POSITION: self._get_home,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
            mav.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_interval,
        }

    def on_message(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        """Handle COMMAND_LONG / COMMAND_INT addressed to us: the ACK first, then replies."""
        cmd = Command.from_message(msg)
        handler = self._handlers.get(cmd.command)
        infinite = [n for n, v in enumerate(cmd.p, start=1) if math.isinf(v)]
        if handler is None:
            result, extra = _UNSUPPORTED, []
        elif infinite:
            result, extra = _DENIED, self._text_out(
                mav.MAV_SEVERITY_WARNING, f"Command {cmd.command} denied: param{infinite[0]} is infinite"
            )
        else:
            result, extra = handler(cmd, sender, now_s)
        ack = mav.MAVLink_command_ack_message(
            cmd.command, result, 0, 0, sender.system_id, sender.component_id
        )
        return [reply(ack, sender)] + extra

    # ----- helpers --------------------------------------------------------

    def _text_out(self, severity: int, text: str) -> list[Out]:
        return [Out(m, broadcast=True) for m in self._text.build(severity, text)]

    def _result(self, outcome: CommandResult, what: str) -> tuple[int, list[Out]]:
        """The vehicle's MAV_RESULT; a refusal's reason (already a whole line) goes out as STATUSTEXT."""
        if outcome.accepted:
            return _ACCEPTED, []
        severity = mav.MAV_SEVERITY_CRITICAL if what == "Arming" else mav.MAV_SEVERITY_WARNING
        text = outcome.reason or f"{what} denied: {outcome.result.name.lower()}"
        return int(outcome.result), self._text_out(severity, text)

    def _mode(self, mode: Px4Mode) -> tuple[int, list[Out]]:
        return self._result(self._vehicle.set_mode(mode), mode.name)

    # ----- flight ---------------------------------------------------------

    def _arm_disarm(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        arm = cmd.p[0]
        force = cmd.p[1] == FORCE_MAGIC
        if arm == 1.0:
            return self._result(self._vehicle.arm(force), "Arming")
        if arm == 0.0:
            return self._result(self._vehicle.disarm(force), "Disarming")
        return _DENIED, []

    def _takeoff(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        alt = cmd.p[6]
        alt_rel_m: float | None = None
        if math.isfinite(alt):
            # PX4 reads p7 as AMSL. Below home AMSL it cannot be meant that way
            # (MAVProxy's `takeoff 10`), so it is taken as height above home.
            home = self._vehicle.snapshot().home
            alt_rel_m = alt - home.alt_amsl_m if home is not None and alt >= home.alt_amsl_m else alt
            if alt_rel_m <= 0.0:
                return _DENIED, self._text_out(mav.MAV_SEVERITY_WARNING, f"Takeoff altitude {alt} m invalid")
            ceiling_m = float(self._vehicle.params["GF_MAX_VER_DIST"])
            if alt_rel_m > ceiling_m:
                return _DENIED, self._text_out(
                    mav.MAV_SEVERITY_WARNING,
                    f"Takeoff denied: {alt_rel_m:.1f} m above home is over the ceiling GF_MAX_VER_DIST {ceiling_m:g} m",
                )
        return self._result(self._vehicle.takeoff(alt_rel_m), "Takeoff")

    def _set_mode(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        mode = mode_from_set_mode(cmd.p[0], cmd.p[1], cmd.p[2])
        if mode is None:
            return _TEMP_REJECTED, self._text_out(mav.MAV_SEVERITY_WARNING, "Mode not supported")
        return self._mode(mode)

    def _mission_start(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        total = len(self._vehicle.mission())
        first = _finite_int(cmd.p[0])
        if total == 0 or first is None or not -1 <= first < total:
            return _DENIED, self._text_out(mav.MAV_SEVERITY_WARNING, "Mission start: no valid mission item")
        outcome = self._vehicle.start_mission(None if first == -1 else first)
        return self._result(outcome, "Mission start")

    def _set_mission_current(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        seq = _finite_int(cmd.p[0])
        if seq is None or not 0 <= seq < len(self._vehicle.mission()):
            return _DENIED, self._text_out(mav.MAV_SEVERITY_WARNING, "WP CURR CMD: Not in list")
        return _ACCEPTED, self._mission.set_current(seq, now_s)

    def _reposition(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        flags = _finite_int(cmd.p[1])
        if flags is None or not flags & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            return _UNSUPPORTED, []
        if cmd.frame >= 0 and cmd.frame not in _GLOBAL_FRAMES:
            return _UNSUPPORTED, []
        snap = self._vehicle.snapshot()
        lat, lon, alt = cmd.p[4], cmd.p[5], cmd.p[6]
        lat = lat if math.isfinite(lat) and lat != 0.0 else snap.lat_deg
        lon = lon if math.isfinite(lon) and lon != 0.0 else snap.lon_deg
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return _DENIED, []
        if not math.isfinite(alt):
            alt = snap.alt_amsl_m
        elif cmd.frame in _RELATIVE_FRAMES:
            if snap.home is None:
                return _TEMP_REJECTED, []
            alt += snap.home.alt_amsl_m
        limits = flight_limits(self._vehicle)
        if limits is not None:
            reason = altitude_problem(alt, limits) or distance_problem(
                (snap.lat_deg, snap.lon_deg), (lat, lon), "target", limits
            )
            if reason is not None:
                return _DENIED, self._text_out(mav.MAV_SEVERITY_WARNING, f"Reposition denied: {reason}")
        return self._result(self._vehicle.goto(lat, lon, alt), "Reposition")

    def _change_speed(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        speed = cmd.p[1]
        if math.isnan(speed) or speed in (SPEED_NO_CHANGE, SPEED_DEFAULT):
            return _ACCEPTED, []  # NaN (unset) / -1: no change; -2 (default) keeps it too
        speed_type = _finite_int(cmd.p[0])
        limit = speed_limit_mps(speed_type if speed_type is not None else 1)
        if not 0.0 < speed <= limit:
            return _DENIED, self._text_out(
                mav.MAV_SEVERITY_WARNING, f"Change speed denied: {speed} m/s outside (0, {limit:g}]"
            )
        result = self._vehicle.params.set("MPC_XY_CRUISE", speed)
        if not result.ok:
            return _DENIED, self._text_out(mav.MAV_SEVERITY_WARNING, result.reason)
        return _ACCEPTED, []

    # ----- messages and streams --------------------------------------------

    def _send_once(self, msg_id: int | None, to: Sender) -> tuple[int, list[Out]]:
        msgs = None if msg_id is None else self._one_shot(msg_id)
        if msgs is None:
            return _DENIED, []
        return _ACCEPTED, [reply(m, to) for m in msgs]

    def _request_message(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        return self._send_once(_finite_int(cmd.p[0]), sender)

    def _request_capabilities(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        return self._send_once(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, sender)

    def _get_home(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        return self._send_once(mav.MAVLINK_MSG_ID_HOME_POSITION, sender)

    def _set_interval(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        msg_id, interval = _finite_int(cmd.p[0]), cmd.p[1]
        scheduler = self._schedulers.get(sender.link)
        if msg_id is None or not math.isfinite(interval) or scheduler is None:
            return _FAILED, []
        ok = scheduler.set_interval(msg_id, interval, now_s)
        return (_ACCEPTED if ok else _FAILED), []

    def _get_interval(self, cmd: Command, sender: Sender, now_s: float) -> tuple[int, list[Out]]:
        msg_id = _finite_int(cmd.p[0])
        scheduler = self._schedulers.get(sender.link)
        if msg_id is None or scheduler is None or not 0 <= msg_id < 2**16:
            return _FAILED, []
        msg_reply = mav.MAVLink_message_interval_message(msg_id, scheduler.interval_us(msg_id))
        return _ACCEPTED, [reply(msg_reply, sender)]
