"""COMMAND_LONG delivery, sans-IO: send, match the COMMAND_ACK, resend on timeout.

``sender = CommandSender(arm(), target_system=1)``; ``sender.start(now_s)`` returns
the messages to send; feed every received message to ``sender.on_message(msg,
now_s)`` and call ``sender.on_tick(now_s)`` often; both return more messages to
send. When ``sender.done`` is true, ``sender.result`` holds the vehicle's
MAV_RESULT or a timeout. Resends increment ``confirmation`` as the MAVLink
command protocol asks; after MAV_RESULT_IN_PROGRESS the sender stops resending
and waits for the final ACK. Mode changes use MAV_CMD_DO_SET_MODE with PX4
main/sub modes, as MAVSDK and QGC do; unused parameters are NaN (PX4 convention).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from groundnav.link import messages as mav
from groundnav.model.modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Px4Mode, mode_from_name

NAN = math.nan

MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LAND = 21
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_REQUEST_MESSAGE = 512
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
#: COMPONENT_ARM_DISARM param2 that forces a disarm in flight (PX4 and ArduPilot).
FORCE_DISARM_MAGIC = 21196.0


@dataclass(frozen=True)
class CommandRequest:
    """A COMMAND_LONG to send.

    Attributes:
        command: MAV_CMD id.
        params: param1..param7 (NaN = unset).
        description: what the user asked for, for messages ("arm", "set mode HOLD").
    """

    command: int
    params: tuple[float, float, float, float, float, float, float]
    description: str


def _request(command: int, description: str, *params: float) -> CommandRequest:
    padded = (tuple(float(p) for p in params) + (NAN,) * 7)[:7]
    return CommandRequest(command, padded, description)  # type: ignore[arg-type]


def arm() -> CommandRequest:
    """MAV_CMD_COMPONENT_ARM_DISARM param1 = 1."""
    return _request(MAV_CMD_COMPONENT_ARM_DISARM, "arm", 1.0, 0.0)


def disarm(force: bool = False) -> CommandRequest:
    """MAV_CMD_COMPONENT_ARM_DISARM param1 = 0 (param2 = 21196 forces it in flight)."""
    return _request(MAV_CMD_COMPONENT_ARM_DISARM, "force disarm" if force else "disarm",
                    0.0, FORCE_DISARM_MAGIC if force else 0.0)


def takeoff(alt_amsl_m: float | None = None) -> CommandRequest:
    """MAV_CMD_NAV_TAKEOFF; PX4 reads param7 as AMSL altitude, NaN = its MIS_TAKEOFF_ALT.

    Args:
        alt_amsl_m: target altitude above mean sea level, m (None: the vehicle's default).

    Raises:
        ValueError: a non-finite altitude.
    """
    if alt_amsl_m is None:
        return _request(MAV_CMD_NAV_TAKEOFF, "takeoff")
    if not math.isfinite(alt_amsl_m):
        raise ValueError(f"takeoff altitude must be finite, got {alt_amsl_m!r}")
    return _request(MAV_CMD_NAV_TAKEOFF, f"takeoff to {alt_amsl_m:.1f} m AMSL", NAN, NAN, NAN, NAN, NAN, NAN, alt_amsl_m)


def land() -> CommandRequest:
    """MAV_CMD_NAV_LAND at the current position."""
    return _request(MAV_CMD_NAV_LAND, "land")


def set_mode(mode: Px4Mode | str) -> CommandRequest:
    """MAV_CMD_DO_SET_MODE with the PX4 main/sub mode.

    Raises:
        ValueError: unknown mode name.
    """
    if isinstance(mode, str):
        mode = mode_from_name(mode)
    return _request(MAV_CMD_DO_SET_MODE, f"set mode {mode.name}",
                    float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode.main), float(mode.sub))


def rtl() -> CommandRequest:
    """Return to launch (PX4 AUTO.RTL via DO_SET_MODE)."""
    return _named(set_mode("RTL"), "rtl")


def hold() -> CommandRequest:
    """Hold position (PX4 AUTO.LOITER via DO_SET_MODE)."""
    return _named(set_mode("HOLD"), "hold")


def mission_start() -> CommandRequest:
    """Start or resume the mission (PX4 AUTO.MISSION via DO_SET_MODE, as MAVSDK does)."""
    return _named(set_mode("MISSION"), "mission start")


def request_message(message_id: int) -> CommandRequest:
    """MAV_CMD_REQUEST_MESSAGE: ask the vehicle to send one message now (e.g. 242 HOME_POSITION)."""
    return _request(MAV_CMD_REQUEST_MESSAGE, f"request message {message_id}", float(message_id))


def _named(request: CommandRequest, description: str) -> CommandRequest:
    return CommandRequest(request.command, request.params, description)


@dataclass(frozen=True)
class CommandResult:
    """How a command ended.

    Attributes:
        description: the request's description.
        command: MAV_CMD id.
        result: MAV_RESULT from the vehicle, None if no final ACK came.
        attempts: transmissions made.
        progress_pct: last IN_PROGRESS progress, None if none.
    """

    description: str
    command: int
    result: int | None
    attempts: int
    progress_pct: int | None = None

    @property
    def ok(self) -> bool:
        """True when the vehicle answered MAV_RESULT_ACCEPTED."""
        return self.result == MAV_RESULT_ACCEPTED

    @property
    def result_name(self) -> str:
        """``"ACCEPTED"``, ``"TEMPORARILY_REJECTED"``, ... or ``"TIMEOUT"``."""
        if self.result is None:
            return "TIMEOUT"
        return mav.enum_name("MAV_RESULT", self.result).removeprefix("MAV_RESULT_")

    def describe(self) -> str:
        """One line for the terminal."""
        if self.result is None:
            return f"{self.description}: no COMMAND_ACK after {self.attempts} attempt(s)"
        return f"{self.description}: {self.result_name}"


class CommandSender:
    """Delivers one `CommandRequest` to one vehicle component."""

    def __init__(
        self,
        request: CommandRequest,
        target_system: int,
        target_component: int = 1,
        source_system: int = 255,
        ack_timeout_s: float = 1.0,
        retries: int = 3,
        in_progress_timeout_s: float = 10.0,
        on_progress: Callable[[str], None] | None = None,
    ) -> None:
        """Args:
            request: what to send.
            target_system, target_component: the vehicle's ids.
            source_system: our system id; ACKs addressed to another GCS are ignored.
            ack_timeout_s: resend when no ACK arrived within this, s.
            retries: resends after the first transmission.
            in_progress_timeout_s: wait for the next ACK after IN_PROGRESS, s.
            on_progress: called with a line for each resend or progress report.
        """
        self.request = request
        self.target_system = target_system
        self.target_component = target_component
        self.source_system = source_system
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        self.in_progress_timeout_s = in_progress_timeout_s
        self._on_progress = on_progress
        self._attempts = 0
        self._deadline_s = math.inf
        self._in_progress = False
        self._progress_pct: int | None = None
        self.result: CommandResult | None = None

    @property
    def done(self) -> bool:
        """True once a final ACK arrived or the retries ran out."""
        return self.result is not None

    def start(self, now_s: float) -> list[Any]:
        """Begin; returns the first COMMAND_LONG."""
        return [self._transmit(now_s)]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Handle a received message; only this command's COMMAND_ACK matters."""
        if self.done or not self._is_our_ack(msg):
            return []
        if msg.result == MAV_RESULT_IN_PROGRESS:
            self._in_progress = True
            self._progress_pct = int(msg.progress) if msg.progress <= 100 else None
            self._deadline_s = now_s + self.in_progress_timeout_s
            self._report(f"{self.request.description}: in progress"
                         + ("" if self._progress_pct is None else f" {self._progress_pct}%"))
            return []
        self._finish(int(msg.result))
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Resend or give up when the ACK timeout expired."""
        if self.done or now_s < self._deadline_s:
            return []
        if self._in_progress or self._attempts > self.retries:
            self._finish(None)
            return []
        self._report(f"{self.request.description}: no ACK, resending ({self._attempts + 1}/{self.retries + 1})")
        return [self._transmit(now_s)]

    def _is_our_ack(self, msg: Any) -> bool:
        if msg.get_type() != "COMMAND_ACK" or msg.command != self.request.command:
            return False
        if msg.get_srcSystem() != self.target_system:
            return False
        target = getattr(msg, "target_system", 0)
        return target in (0, self.source_system)

    def _transmit(self, now_s: float) -> Any:
        p = self.request.params
        msg = mav.make(
            "COMMAND_LONG",
            target_system=self.target_system,
            target_component=self.target_component,
            command=self.request.command,
            confirmation=min(self._attempts, 255),
            param1=p[0], param2=p[1], param3=p[2], param4=p[3], param5=p[4], param6=p[5], param7=p[6],
        )
        self._attempts += 1
        self._deadline_s = now_s + self.ack_timeout_s
        return msg

    def _finish(self, result: int | None) -> None:
        self.result = CommandResult(self.request.description, self.request.command, result,
                                    self._attempts, self._progress_pct)

    def _report(self, line: str) -> None:
        if self._on_progress is not None:
            self._on_progress(line)
