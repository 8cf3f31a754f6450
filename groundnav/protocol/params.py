"""Parameter set with echo confirmation and read by name, sans-IO (the `Station.run` machine shape).

Integers travel bytewise (the int32 bit pattern in the float field), as PX4 and the
simulator do. PARAM_SET is resent until a PARAM_VALUE with the same name comes back or the deadline
passes; the echoed value decides: equal (to float32 precision) is confirmed, different
means the vehicle refused or clamped it, and the echo is reported verbatim with the
vehicle's reason: PX4 and vehicle-sim follow a refused set's PARAM_VALUE with a
STATUSTEXT naming the parameter, which the set waits `REASON_WAIT_S` for.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from groundnav.link import messages as mav

#: MAV_PARAM_TYPE sent with a set: INT32 for integer parameters, REAL32 otherwise.
PARAM_TYPE_INT32 = 6
PARAM_TYPE_REAL32 = 9
#: MAV_PARAM_TYPE values that are integers (UINT8 ... INT64).
INTEGER_TYPES = frozenset(range(1, 9))
#: After a refusing echo, how long to wait for the STATUSTEXT that says why, s.
REASON_WAIT_S = 0.5


def int32_to_wire(value: int) -> float:
    """The float whose bits are the int32 `value` (PX4's bytewise encoding)."""
    return struct.unpack("<f", struct.pack("<i", value))[0]


def wire_to_int32(value: float) -> int:
    """The int32 carried bytewise in a float param field."""
    return struct.unpack("<i", struct.pack("<f", value))[0]


def decode_value(msg: Any) -> tuple[float, bool]:
    """(value, is_int) of a PARAM_VALUE; integer types are decoded bytewise, as PX4 sends them."""
    if int(msg.param_type) in INTEGER_TYPES:
        return float(wire_to_int32(float(msg.param_value))), True
    return float(msg.param_value), False


def param_name(msg: Any) -> str:
    """The parameter name of a PARAM_VALUE/PARAM_SET (bytes or str, NUL-padded)."""
    raw = msg.param_id
    text = raw.decode("utf-8", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)
    return text.split("\x00", 1)[0]


@dataclass(frozen=True)
class ParamSetResult:
    """How a set ended.

    Attributes:
        ok: The vehicle echoed the requested value.
        echoed: The echoed value, NaN when no echo came.
        text: One line for the user.
    """

    ok: bool
    echoed: float
    text: str


class _AwaitParamValue:
    """Send a request until the named PARAM_VALUE comes back or the deadline passes."""

    def __init__(self, name: str, target_system: int, target_component: int, resend_s: float, timeout_s: float) -> None:
        self.name = name
        self.target_system = target_system
        self.target_component = target_component
        self.resend_s = resend_s
        self.timeout_s = timeout_s
        self.result: ParamSetResult | None = None
        #: The MAV_PARAM_TYPE of the answer was an integer type (None before an answer).
        self.answer_is_int: bool | None = None
        self._next_send_s = math.inf
        self._deadline_s = math.inf

    @property
    def done(self) -> bool:
        """True once answered or timed out."""
        return self.result is not None

    def _message(self) -> Any:
        raise NotImplementedError

    def _answered(self, value: float) -> ParamSetResult:
        raise NotImplementedError

    def start(self, now_s: float) -> list[Any]:
        """Send the first request."""
        self._deadline_s = now_s + self.timeout_s
        self._next_send_s = now_s + self.resend_s
        return [self._message()]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Look for the PARAM_VALUE."""
        if self.done or msg.get_type() != "PARAM_VALUE" or param_name(msg) != self.name:
            return []
        if msg.get_srcSystem() != self.target_system:
            return []
        value, self.answer_is_int = decode_value(msg)
        self.result = self._answered(value)
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Resend, or give up at the deadline."""
        if self.done:
            return []
        if now_s >= self._deadline_s:
            self.result = ParamSetResult(False, math.nan, f"no PARAM_VALUE for {self.name} within {self.timeout_s:g} s")
            return []
        if now_s >= self._next_send_s:
            self._next_send_s = now_s + self.resend_s
            return [self._message()]
        return []


class ParamSet(_AwaitParamValue):
    """Set one parameter and wait for its PARAM_VALUE echo.

    Args:
        name: Parameter name (at most 16 characters).
        value: New value.
        is_int: Send as INT32 (PX4 encodes integers bitwise in the float field).
        target_system: Vehicle system id.
        target_component: Vehicle component id.
        resend_s: Resend period, s.
        timeout_s: Give up after this long without an echo, s.
    """

    def __init__(
        self,
        name: str,
        value: float,
        is_int: bool,
        target_system: int,
        target_component: int = 1,
        resend_s: float = 0.5,
        timeout_s: float = 3.0,
    ) -> None:
        super().__init__(name, target_system, target_component, resend_s, timeout_s)
        self.value = value
        self.is_int = is_int
        self._refused: ParamSetResult | None = None
        self._reason_deadline_s = math.inf

    def _message(self) -> Any:
        return mav.make(
            "PARAM_SET",
            target_system=self.target_system,
            target_component=self.target_component,
            param_id=self.name,
            param_value=int32_to_wire(int(self.value)) if self.is_int else float(self.value),
            param_type=PARAM_TYPE_INT32 if self.is_int else PARAM_TYPE_REAL32,
        )

    def _answered(self, echoed: float) -> ParamSetResult:
        if math.isclose(echoed, self.value, rel_tol=1e-6, abs_tol=1e-9):
            return ParamSetResult(True, echoed, f"confirmed: vehicle echoed {echoed:g}")
        return ParamSetResult(False, echoed, f"refused: vehicle kept {echoed:g} (asked {self.value:g})")

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Look for the echo, then (after a refusal) for the STATUSTEXT that gives the reason."""
        if self._refused is None:
            super().on_message(msg, now_s)
            if self.result is not None and not self.result.ok:  # hold it back until the reason comes
                self._refused, self.result = self.result, None
                self._reason_deadline_s = now_s + REASON_WAIT_S
            return []
        if msg.get_type() == "STATUSTEXT" and msg.get_srcSystem() == self.target_system:
            raw = msg.text
            text = (raw.decode("utf-8", "replace") if isinstance(raw, (bytes, bytearray)) else str(raw)).split("\x00")[0]
            if self.name in text:
                r = self._refused
                self.result = ParamSetResult(False, r.echoed, f"refused: {text.strip()} (vehicle kept {r.echoed:g})")
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Resend; after a refusal without a reason, report it when the wait is over."""
        if self._refused is not None:
            if self.result is None and now_s >= self._reason_deadline_s:
                self.result = self._refused
            return []
        return super().on_tick(now_s)


class ParamRead(_AwaitParamValue):
    """Read one parameter (PARAM_REQUEST_READ by name); ``result.echoed`` is its value.

    Args:
        name: Parameter name (at most 16 characters).
        target_system: Vehicle system id.
        target_component: Vehicle component id.
        resend_s: Resend period, s.
        timeout_s: Give up after this long without an answer, s.
    """

    def __init__(
        self, name: str, target_system: int, target_component: int = 1, resend_s: float = 0.5, timeout_s: float = 3.0
    ) -> None:
        super().__init__(name, target_system, target_component, resend_s, timeout_s)

    def _message(self) -> Any:
        return mav.make(
            "PARAM_REQUEST_READ",
            target_system=self.target_system,
            target_component=self.target_component,
            param_id=self.name,
            param_index=-1,
        )

    def _answered(self, value: float) -> ParamSetResult:
        return ParamSetResult(True, value, f"{self.name} = {value:g}")
