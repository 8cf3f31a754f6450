"""Mission transfers (upload, download, clear, set current) as sans-IO state machines.

Each transfer is driven the same way, with time passed in (seconds, any monotonic
origin), so tests run on a fake clock::

    up = MissionUpload(mission.items, target_system=1, target_component=1)
    send_all(up.start(now_s))
    while not up.done:
        send_all(up.on_message(msg, now_s))   # for each message received
        send_all(up.on_tick(now_s))           # every few tens of ms
    up.result                                 # TransferResult

Messages in and out are pymavlink `common` dialect message objects; the link packs
them. Messages from other systems, for another GCS or another mission type are
ignored.

Another ground station's transfer is detected, never merged: the vehicle's mission
messages addressed to another (system, component) are noted, not answered, and a
refusal (MAV_MISSION_DENIED, or OPERATION_CANCELLED when the other took the service
over) after such traffic or the vehicle's STATUSTEXT "mission transfer in progress"
ends the transfer as BUSY: "another ground station is transferring a mission".

Retries (the `TransferOptions` every transfer takes as keywords): the message that
awaits an answer is resent every `resend_interval_s` (default 0.25 s, PX4's re-request
period) for as long as the transfer progresses; it fails with TIMEOUT only when no
progress (a new item requested or received, the final ACK) happens for
`item_timeout_s` (default 5 s), about 20 tries per item. So a lossy link slows a
transfer down but does not break it. A MISSION_ACK error from the vehicle ends the
transfer at once and its MAV_MISSION_RESULT is reported verbatim, except
INVALID_SEQUENCE, which ArduPilot sends for an out-of-order item while the transfer
goes on.

The vehicle's deprecated MISSION_REQUEST is answered in kind with MISSION_ITEM (float
lat/lon, as QGC does); MISSION_REQUEST_INT with MISSION_ITEM_INT.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any, TypedDict, Unpack

from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import GLOBAL_FRAMES, LOCAL_FRAMES, MissionItem, MissionType

#: MISSION_ITEM_INT's "unset" marker for x/y (NaN in the model).
INT32_UNSET = 2**31 - 1
#: MISSION_CURRENT.total when the vehicle has no mission.
NO_MISSION_TOTAL = 65535

MAV_MISSION_ACCEPTED = mavlink.MAV_MISSION_ACCEPTED
MAV_MISSION_INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE
MAV_MISSION_OPERATION_CANCELLED = mavlink.MAV_MISSION_OPERATION_CANCELLED
MAV_MISSION_DENIED = mavlink.MAV_MISSION_DENIED
#: The vehicle's STATUSTEXT when another client holds its mission service.
BUSY_TEXT = "mission transfer in progress"
_MISSION_MESSAGES = frozenset(
    {"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_COUNT", "MISSION_ACK"}
)

#: A progress callback: (items done, items in total).
ProgressCallback = Callable[[int, int], None]


def mission_result_name(code: int) -> str:
    """The MAV_MISSION_RESULT name of a code ("MAV_MISSION_NO_SPACE"), or "code N"."""
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(code)
    if entry is None or entry.name.endswith("ENUM_END"):
        return f"MAV_MISSION_RESULT {code}"
    return entry.name


class TransferStatus(Enum):
    """How a transfer ended."""

    ACCEPTED = "accepted"
    REJECTED = "rejected"
    TIMEOUT = "timeout"
    CANCELLED = "cancelled"
    PROTOCOL_ERROR = "protocol error"
    BUSY = "busy"


@dataclass(frozen=True)
class TransferResult:
    """The outcome of a mission transfer.

    Attributes:
        status: How it ended.
        mission_result: The MAV_MISSION_RESULT of the vehicle's MISSION_ACK, verbatim,
            or None when no ACK decided it (timeout, cancel, set current).
        detail: One line for the user ("vehicle answered MAV_MISSION_NO_SPACE (4)").
    """

    status: TransferStatus
    mission_result: int | None
    detail: str

    @property
    def ok(self) -> bool:
        """True when the vehicle accepted the transfer."""
        return self.status is TransferStatus.ACCEPTED

    def __str__(self) -> str:
        return f"{self.status.value}: {self.detail}"


def encode_item(
    item: MissionItem,
    seq: int,
    target_system: int,
    target_component: int,
    mission_type: int = MissionType.MISSION,
) -> Any:
    """A MISSION_ITEM_INT carrying one item.

    Global frames carry lat/lon as degE7, local frames x/y as m * 1e4, other frames
    param5/6 as plain integers; NaN becomes INT32_MAX ("unset").

    Args:
        item: The item.
        seq: Its sequence number.
        target_system: Vehicle system id.
        target_component: Vehicle component id.
        mission_type: MAV_MISSION_TYPE.

    Returns:
        The pymavlink message.

    Raises:
        ValueError: lat/lon (or x/y) do not fit an int32 after scaling.
    """
    scale = 1e7 if item.frame in GLOBAL_FRAMES else 1e4 if item.frame in LOCAL_FRAMES else 1.0
    x = _to_int32(item.lat_deg * scale, seq, "lat_deg")
    y = _to_int32(item.lon_deg * scale, seq, "lon_deg")
    return _item_message(
        mavlink.MAVLink_mission_item_int_message,
        item, seq, x, y, target_system, target_component, mission_type,
    )


def _item_message(
    message_class: Any,
    item: MissionItem,
    seq: int,
    x: float,
    y: float,
    target_system: int,
    target_component: int,
    mission_type: int,
) -> Any:
    # MISSION_ITEM and MISSION_ITEM_INT have the same fields; only x/y's encoding differs.
    return message_class(
        target_system,
        target_component,
        seq,
        int(item.frame),
        int(item.command),
        int(item.current),
        int(item.autocontinue),
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        x,
        y,
        item.alt_m,
        int(mission_type),
    )


def decode_item(msg: Any) -> MissionItem:
    """The item a MISSION_ITEM_INT (or legacy float MISSION_ITEM) carries.

    Args:
        msg: The pymavlink message.

    Returns:
        The item; INT32_MAX x/y become NaN.
    """
    if msg.get_type() == "MISSION_ITEM":
        x, y = float(msg.x), float(msg.y)
    else:
        scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1e4 if msg.frame in LOCAL_FRAMES else 1.0
        x = math.nan if msg.x == INT32_UNSET else msg.x / scale
        y = math.nan if msg.y == INT32_UNSET else msg.y / scale
    params = (
        float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4), x, y, float(msg.z)
    )
    return MissionItem.from_params(
        msg.command, msg.frame, params, current=bool(msg.current), autocontinue=bool(msg.autocontinue)
    )


def _to_int32(value: float, seq: int, field: str) -> int:
    if math.isnan(value):
        return INT32_UNSET
    scaled = round(value) if math.isfinite(value) else None
    if scaled is None or not -(2**31) <= scaled < INT32_UNSET:
        raise ValueError(f"item {seq}, {field}: {value} does not fit MISSION_ITEM_INT")
    return scaled


class TransferOptions(TypedDict, total=False):
    """The keyword options every transfer takes.

    Attributes:
        resend_interval_s: Resend period of the message awaiting an answer, s (default 0.25).
        item_timeout_s: Give up after this long without progress, s (default 5).
        own_system: The GCS system id; when given, messages for other GCSs are ignored.
        own_component: The GCS component id; when given too, messages for another
            component of that system are ignored (another groundnav process).
    """

    resend_interval_s: float
    item_timeout_s: float
    own_system: int | None
    own_component: int | None


class _Transfer(ABC):
    """What every transfer shares: partner filter, resend timer, deadline, result."""

    def __init__(
        self,
        target_system: int,
        target_component: int,
        mission_type: int,
        *,
        resend_interval_s: float = 0.25,
        item_timeout_s: float = 5.0,
        own_system: int | None = None,
        own_component: int | None = None,
    ) -> None:
        if not resend_interval_s > 0 or not item_timeout_s > 0:
            raise ValueError("resend_interval_s and item_timeout_s must be > 0")
        self.target_system = target_system
        self.target_component = target_component
        self.mission_type = int(mission_type)
        self.resend_interval_s = resend_interval_s
        self.item_timeout_s = item_timeout_s
        self.resends = 0
        self._own_system = own_system
        self._own_component = own_component
        self._other_gcs_seen = False
        self._result: TransferResult | None = None
        self._started = False
        self._pending: Any = None
        self._t_sent_s = 0.0
        self._t_progress_s = 0.0

    @property
    def done(self) -> bool:
        """True once the transfer has ended (see `result`)."""
        return self._result is not None

    @property
    def result(self) -> TransferResult | None:
        """The outcome, or None while the transfer runs."""
        return self._result

    def start(self, now_s: float) -> list[Any]:
        """Begin the transfer.

        Args:
            now_s: Current time, s.

        Returns:
            Messages to send.

        Raises:
            RuntimeError: The transfer was already started.
        """
        if self._started:
            raise RuntimeError("transfer already started")
        self._started = True
        self._t_progress_s = now_s
        return self._begin(now_s)

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Feed one received message.

        Args:
            msg: A pymavlink message from the link (any type; unrelated ones are ignored).
            now_s: Current time, s.

        Returns:
            Messages to send.
        """
        if self.done or not self._started:
            return []
        if self._from_vehicle(msg) and self._sign_of_another_gcs(msg):
            self._other_gcs_seen = True
        if not self._from_partner(msg):
            return []
        return self._handle(msg, now_s)

    def on_tick(self, now_s: float) -> list[Any]:
        """Advance time: resend what awaits an answer, or give up at the deadline.

        Args:
            now_s: Current time, s.

        Returns:
            Messages to send.
        """
        if self.done or not self._started:
            return []
        if now_s - self._t_progress_s >= self.item_timeout_s:
            self._finish(TransferStatus.TIMEOUT, None, self._timeout_detail())
            return []
        if self._pending is not None and now_s - self._t_sent_s >= self.resend_interval_s:
            self.resends += 1
            self._t_sent_s = now_s
            return [self._pending]
        return []

    def cancel(self, now_s: float) -> list[Any]:
        """Abandon the transfer (result CANCELLED).

        Args:
            now_s: Current time, s.

        Returns:
            Messages to send (a MISSION_ACK OPERATION_CANCELLED for item transfers).
        """
        if self.done:
            return []
        self._finish(TransferStatus.CANCELLED, None, "cancelled by the user")
        return self._cancel_messages() if self._started else []

    @abstractmethod
    def _begin(self, now_s: float) -> list[Any]:
        """The first messages of the transfer."""

    @abstractmethod
    def _handle(self, msg: Any, now_s: float) -> list[Any]:
        """React to a message from the partner."""

    @abstractmethod
    def _timeout_detail(self) -> str:
        """Why the transfer timed out, for the user."""

    def _cancel_messages(self) -> list[Any]:
        return []

    def _send(self, msg: Any, now_s: float) -> list[Any]:
        """Send `msg` and resend it on timeout until something else replaces it."""
        self._pending = msg
        self._t_sent_s = now_s
        return [msg]

    def _finish(self, status: TransferStatus, mission_result: int | None, detail: str) -> None:
        self._pending = None
        self._result = TransferResult(status, mission_result, detail)

    def _ack(self, result: int) -> Any:
        return mavlink.MAVLink_mission_ack_message(
            self.target_system, self.target_component, result, self.mission_type
        )

    def _from_vehicle(self, msg: Any) -> bool:
        if msg.get_srcSystem() != self.target_system:
            return False
        return self.target_component == 0 or msg.get_srcComponent() == self.target_component

    def _for_us(self, msg: Any) -> bool:
        target = getattr(msg, "target_system", None)
        if self._own_system is not None and target not in (None, 0, self._own_system):
            return False
        component = getattr(msg, "target_component", None)
        if self._own_component is not None and component not in (None, 0, self._own_component):
            return target in (None, 0)  # a broadcast to the system is still ours
        return True

    def _sign_of_another_gcs(self, msg: Any) -> bool:
        """The vehicle's mission traffic with another client, or its "busy" text."""
        if msg.get_type() == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode("ascii", "replace")
            return BUSY_TEXT in text
        return self._own_system is not None and msg.get_type() in _MISSION_MESSAGES and not self._for_us(msg)

    def _from_partner(self, msg: Any) -> bool:
        if not self._from_vehicle(msg) or not self._for_us(msg):
            return False
        msg_type = getattr(msg, "mission_type", None)
        return msg_type is None or self._type_matches(msg_type)

    def _type_matches(self, msg_type: int) -> bool:
        return msg_type == self.mission_type

    def _rejected(self, result: int, when: str) -> None:
        answer = f"vehicle answered {mission_result_name(result)} ({result}) {when}"
        if result in (MAV_MISSION_DENIED, MAV_MISSION_OPERATION_CANCELLED) and self._other_gcs_seen:
            self._finish(
                TransferStatus.BUSY, result, f"another ground station is transferring a mission ({answer})"
            )
        else:
            self._finish(TransferStatus.REJECTED, result, answer)


class _ItemTransfer(_Transfer):
    """Upload or download: reports progress; a cancel sends MISSION_ACK OPERATION_CANCELLED."""

    def __init__(
        self,
        target_system: int,
        target_component: int,
        mission_type: int,
        on_progress: ProgressCallback | None,
        **options: Unpack[TransferOptions],
    ) -> None:
        super().__init__(target_system, target_component, mission_type, **options)
        self._on_progress = on_progress

    def _progressed(self, now_s: float, done: int, total: int) -> None:
        self._t_progress_s = now_s
        if self._on_progress is not None:
            self._on_progress(done, total)

    def _cancel_messages(self) -> list[Any]:
        return [self._ack(MAV_MISSION_OPERATION_CANCELLED)]


class MissionUpload(_ItemTransfer):
    """Upload items to the vehicle (MISSION_COUNT, then answer each request).

    Args:
        items: The items, uploaded as seq 0..n-1 exactly as given (`current` flags
            included). An empty sequence clears the vehicle's list.
        target_system: Vehicle system id.
        target_component: Vehicle component id (0 = accept answers from any).
        mission_type: MAV_MISSION_TYPE.
        on_progress: Called with (items the vehicle has, total) as that grows.
        **options: Resend period, timeout and own system id (see `TransferOptions`).

    Raises:
        ValueError: An item cannot be encoded, or more than 65535 items.
    """

    def __init__(
        self,
        items: Sequence[MissionItem],
        target_system: int = 1,
        target_component: int = 1,
        mission_type: int = MissionType.MISSION,
        *,
        on_progress: ProgressCallback | None = None,
        **options: Unpack[TransferOptions],
    ) -> None:
        super().__init__(target_system, target_component, mission_type, on_progress, **options)
        if len(items) > 65535:
            raise ValueError(f"{len(items)} items exceed the MAVLink limit of 65535")
        self.count = len(items)
        self._items = tuple(items)
        self._int_messages = [
            encode_item(item, seq, target_system, target_component, mission_type)
            for seq, item in enumerate(items)
        ]
        self._confirmed = -1  # highest seq requested so far
        self._requested_out_of_range: int | None = None

    def _begin(self, now_s: float) -> list[Any]:
        count = mavlink.MAVLink_mission_count_message(
            self.target_system, self.target_component, self.count, self.mission_type
        )
        return self._send(count, now_s)

    def _handle(self, msg: Any, now_s: float) -> list[Any]:
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if not 0 <= seq < self.count:
                self._requested_out_of_range = seq
                return []
            if seq > self._confirmed:
                self._confirmed = seq
                self._progressed(now_s, seq, self.count)
            if kind == "MISSION_REQUEST":
                return self._send(self._float_message(seq), now_s)
            return self._send(self._int_messages[seq], now_s)
        if kind == "MISSION_ACK":
            result = msg.type
            if result == MAV_MISSION_ACCEPTED:
                if self.count == 0 or self._confirmed == self.count - 1:
                    self._progressed(now_s, self.count, self.count)
                    self._finish(
                        TransferStatus.ACCEPTED,
                        result,
                        f"vehicle accepted {self.count} items",
                    )
                else:
                    self._finish(
                        TransferStatus.PROTOCOL_ERROR,
                        result,
                        f"vehicle accepted before requesting item {self.count - 1} "
                        f"(last requested {self._confirmed})",
                    )
            elif result != MAV_MISSION_INVALID_SEQUENCE:
                when = (
                    "to MISSION_COUNT"
                    if self._confirmed < 0
                    else f"after item {self._confirmed} of {self.count}"
                )
                self._rejected(result, when)
        return []

    def _float_message(self, seq: int) -> Any:
        item = self._items[seq]
        return _item_message(
            mavlink.MAVLink_mission_item_message,
            item, seq, item.lat_deg, item.lon_deg,
            self.target_system, self.target_component, self.mission_type,
        )

    def _timeout_detail(self) -> str:
        if self._requested_out_of_range is not None:
            return (
                f"vehicle requested item {self._requested_out_of_range} of a "
                f"{self.count}-item mission, then went silent"
            )
        if isinstance(self._pending, mavlink.MAVLink_mission_count_message):
            return f"no request for item 0 within {self.item_timeout_s:g} s of MISSION_COUNT"
        return (
            f"no request after item {self._confirmed} of {self.count} "
            f"within {self.item_timeout_s:g} s"
        )


class MissionDownload(_ItemTransfer):
    """Download the vehicle's items (MISSION_REQUEST_LIST, then request each).

    Args:
        target_system: Vehicle system id.
        target_component: Vehicle component id (0 = accept answers from any).
        mission_type: MAV_MISSION_TYPE.
        on_progress: Called with (items received, total) as that grows.
        **options: Resend period, timeout and own system id (see `TransferOptions`).
    """

    def __init__(
        self,
        target_system: int = 1,
        target_component: int = 1,
        mission_type: int = MissionType.MISSION,
        *,
        on_progress: ProgressCallback | None = None,
        **options: Unpack[TransferOptions],
    ) -> None:
        super().__init__(target_system, target_component, mission_type, on_progress, **options)
        self.count: int | None = None
        self._received: list[MissionItem] = []

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The downloaded items (complete once `result.ok`), in seq order."""
        return tuple(self._received)

    def _begin(self, now_s: float) -> list[Any]:
        request = mavlink.MAVLink_mission_request_list_message(
            self.target_system, self.target_component, self.mission_type
        )
        return self._send(request, now_s)

    def _handle(self, msg: Any, now_s: float) -> list[Any]:
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            # A repeat answering our resent REQUEST_LIST is harmless; a different count
            # before any item arrived means the vehicle's mission changed: adopt it.
            if self.count is not None and (self._received or msg.count == self.count):
                return []
            self.count = msg.count
            self._progressed(now_s, 0, self.count)
            if self.count == 0:
                return self._complete()
            return self._send(self._request(0), now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.count is not None:
            if msg.seq != len(self._received):
                return []
            self._received.append(decode_item(msg))
            self._progressed(now_s, len(self._received), self.count)
            if len(self._received) == self.count:
                return self._complete()
            return self._send(self._request(len(self._received)), now_s)
        if kind == "MISSION_ACK" and msg.type != MAV_MISSION_ACCEPTED:
            self._rejected(msg.type, f"after {len(self._received)} items")
        return []

    def _complete(self) -> list[Any]:
        self._finish(
            TransferStatus.ACCEPTED, MAV_MISSION_ACCEPTED, f"received {self.count} items"
        )
        return [self._ack(MAV_MISSION_ACCEPTED)]

    def _request(self, seq: int) -> Any:
        return mavlink.MAVLink_mission_request_int_message(
            self.target_system, self.target_component, seq, self.mission_type
        )

    def _timeout_detail(self) -> str:
        if self.count is None:
            return f"no MISSION_COUNT within {self.item_timeout_s:g} s of MISSION_REQUEST_LIST"
        return (
            f"item {len(self._received)} of {self.count} did not arrive "
            f"within {self.item_timeout_s:g} s"
        )


class MissionClear(_Transfer):
    """Clear the vehicle's list (MISSION_CLEAR_ALL until a MISSION_ACK).

    Args:
        target_system: Vehicle system id.
        target_component: Vehicle component id (0 = accept answers from any).
        mission_type: MAV_MISSION_TYPE; ALL (255) clears mission, fence and rally.
        **options: Resend period, timeout without an ACK and own system id (see
            `TransferOptions`).
    """

    def __init__(
        self,
        target_system: int = 1,
        target_component: int = 1,
        mission_type: int = MissionType.MISSION,
        **options: Unpack[TransferOptions],
    ) -> None:
        super().__init__(target_system, target_component, mission_type, **options)

    def _type_matches(self, msg_type: int) -> bool:
        return self.mission_type == MissionType.ALL or msg_type == self.mission_type

    def _begin(self, now_s: float) -> list[Any]:
        clear = mavlink.MAVLink_mission_clear_all_message(
            self.target_system, self.target_component, self.mission_type
        )
        return self._send(clear, now_s)

    def _handle(self, msg: Any, now_s: float) -> list[Any]:
        if msg.get_type() == "MISSION_ACK":
            if msg.type == MAV_MISSION_ACCEPTED:
                self._finish(TransferStatus.ACCEPTED, msg.type, "vehicle cleared its list")
            else:
                self._rejected(msg.type, "to MISSION_CLEAR_ALL")
        return []

    def _timeout_detail(self) -> str:
        return f"no MISSION_ACK within {self.item_timeout_s:g} s of MISSION_CLEAR_ALL"


class MissionSetCurrent(_Transfer):
    """Make item `seq` current (MISSION_SET_CURRENT until MISSION_CURRENT shows it).

    Fails at once (REJECTED, no mission_result) when a MISSION_CURRENT shows the vehicle
    has no mission or fewer than seq + 1 items.

    Args:
        seq: The item to make current.
        target_system: Vehicle system id.
        target_component: Vehicle component id (0 = accept answers from any).
        **options: Resend period, timeout and own system id (see `TransferOptions`).
    """

    def __init__(
        self,
        seq: int,
        target_system: int = 1,
        target_component: int = 1,
        **options: Unpack[TransferOptions],
    ) -> None:
        super().__init__(target_system, target_component, MissionType.MISSION, **options)
        if not 0 <= seq <= 65535:
            raise ValueError(f"seq {seq} is outside 0..65535")
        self.seq = seq

    def _begin(self, now_s: float) -> list[Any]:
        request = mavlink.MAVLink_mission_set_current_message(
            self.target_system, self.target_component, self.seq
        )
        return self._send(request, now_s)

    def _handle(self, msg: Any, now_s: float) -> list[Any]:
        if msg.get_type() != "MISSION_CURRENT":
            return []
        total = getattr(msg, "total", 0)
        if msg.seq == self.seq:
            self._finish(TransferStatus.ACCEPTED, None, f"item {self.seq} is current")
        elif total == NO_MISSION_TOTAL:
            self._finish(TransferStatus.REJECTED, None, "the vehicle has no mission")
        elif 0 < total <= self.seq:
            self._finish(
                TransferStatus.REJECTED,
                None,
                f"item {self.seq} does not exist: the mission has {total} items",
            )
        return []

    def _timeout_detail(self) -> str:
        return f"no MISSION_CURRENT showing item {self.seq} within {self.item_timeout_s:g} s"


Transfer = MissionUpload | MissionDownload | MissionClear | MissionSetCurrent


def drive(
    transfer: Transfer,
    send: Callable[[Any], None],
    receive: Callable[[float], Any | None],
    clock: Callable[[], float],
    poll_s: float = 0.02,
) -> TransferResult:
    """Run a transfer to its end over a blocking link.

    Args:
        transfer: A transfer not yet started.
        send: Sends one message.
        receive: Returns the next received message, or None after waiting at most the
            given number of seconds.
        clock: Monotonic time, s.
        poll_s: Longest wait for a message between ticks, s.

    Returns:
        The transfer's result.
    """
    for out in transfer.start(clock()):
        send(out)
    while not transfer.done:
        msg = receive(poll_s)
        now_s = clock()
        outgoing = transfer.on_message(msg, now_s) if msg is not None else []
        outgoing += transfer.on_tick(now_s)
        for out in outgoing:
            send(out)
    result = transfer.result
    if result is None:  # unreachable: done means a result is set
        raise RuntimeError("transfer ended without a result")
    return result
