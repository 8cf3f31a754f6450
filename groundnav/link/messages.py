"""MAVLink 2 messages without a transport: build, encode and parse frames.

This is the message factory the sans-IO protocol modules use, so they never
import pymavlink's ``mavutil``. The dialect is pymavlink's generated MAVLink 2
``common`` module, imported directly (with the project's additions registered by
``mavlink_dialect``, e.g. COMPONENT_METADATA): the wire version is a property of the
module chosen here, not of the ``MAVLINK20`` environment variable.

Typical use::

    from groundnav.link import messages as mav
    msg = mav.make("MISSION_COUNT", target_system=1, target_component=1,
                   count=5, mission_type=mav.const("MAV_MISSION_TYPE_MISSION"))
    msg.get_type()          # "MISSION_COUNT"
    frames = mav.Encoder(255, 190).encode(msg)
    mav.Parser().feed(frames)   # [msg']
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType
from typing import Any

from mavlink_dialect import common as _dialect

#: The base class of every decoded or built message (``get_type()``, fields as attributes).
MAVLinkMessage = _dialect.MAVLink_message

_CLASSES_BY_NAME = MappingProxyType({cls.msgname: cls for cls in _dialect.mavlink_map.values()})

#: Message id of pymavlink's pseudo-messages for undecodable input (BAD_DATA, UNKNOWN_n).
_PSEUDO_MSG_ID_MAX = -1


def message_class(name: str) -> type:
    """The pymavlink class of a message.

    Args:
        name: MAVLink message name, e.g. ``"HEARTBEAT"`` (case-insensitive).

    Raises:
        ValueError: if the dialect has no such message.
    """
    cls = _CLASSES_BY_NAME.get(name.upper())
    if cls is None:
        raise ValueError(f"unknown MAVLink message {name!r}")
    return cls


def make(name: str, /, **fields: Any) -> MAVLinkMessage:
    """Build a message by name from keyword fields.

    ``str`` values for ``char[]`` fields are UTF-8 encoded. Extension fields may
    be omitted (they default to 0); every other field is required.

    Args:
        name: MAVLink message name, e.g. ``"COMMAND_LONG"``.
        **fields: field values in MAVLink units (degE7, mm, ... as on the wire).

    Returns:
        The message, ready for `Encoder.encode`.

    Raises:
        ValueError: unknown message, unknown field, or a missing required field.
    """
    cls = message_class(name)
    names = cls.fieldnames
    unknown = sorted(set(fields) - set(names))
    if unknown:
        raise ValueError(f"{cls.msgname} has no field(s) {', '.join(unknown)}")
    for field, ftype in zip(names, cls.fieldtypes):
        value = fields.get(field)
        if ftype == "char" and isinstance(value, str):
            fields[field] = value.encode("utf-8")
    try:
        return cls(**fields)
    except TypeError as exc:
        raise ValueError(f"{cls.msgname}: {exc}") from None


def const(name: str) -> int:
    """The value of a MAVLink enum entry, e.g. ``const("MAV_RESULT_ACCEPTED") == 0``.

    Raises:
        ValueError: if the dialect has no such constant.
    """
    value = getattr(_dialect, name, None)
    if not isinstance(value, int) or not name.isupper():
        raise ValueError(f"unknown MAVLink constant {name!r}")
    return value


def enum_name(enum: str, value: int) -> str:
    """The entry name of an enum value, e.g. ``enum_name("MAV_RESULT", 0) == "MAV_RESULT_ACCEPTED"``.

    Returns ``f"{enum}_{value}"`` for values the dialect does not define.
    """
    entry = _dialect.enums.get(enum, {}).get(value)
    if entry is None or entry.name.endswith("_ENUM_END"):
        return f"{enum}_{value}"
    return entry.name


class Encoder:
    """Packs messages into wire frames for one endpoint (ids + running sequence number).

    Not thread-safe: callers sharing one encoder serialise their calls.
    """

    def __init__(self, source_system: int, source_component: int, mavlink2: bool = True) -> None:
        """Args:
            source_system: our system id (1-255).
            source_component: our component id (0-255).
            mavlink2: frame version; False writes MAVLink 1 frames (no extensions).
        """
        if not 1 <= source_system <= 255 or not 0 <= source_component <= 255:
            raise ValueError(f"bad source ids {source_system}/{source_component}")
        self._mav = _dialect.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        self._force_mavlink1 = not mavlink2
        self._now_ticks: Callable[[], int] = lambda: 0

    def set_signing(self, key: bytes | None, link_id: int, now_ticks: Callable[[], int]) -> None:
        """Sign every MAVLink 2 frame with ``key`` from now on (None: stop).

        Each frame's timestamp is the later of ``now_ticks()`` (the wall clock in
        signing units) and the previous frame's + 1; ``link_id`` names our stream.
        """
        signing = self._mav.signing
        signing.secret_key = key
        signing.sign_outgoing = key is not None
        signing.link_id = link_id
        self._now_ticks = now_ticks

    @property
    def signing(self) -> bool:
        """Frames are signed."""
        return bool(self._mav.signing.sign_outgoing)

    @property
    def source_system(self) -> int:
        """Our system id."""
        return self._mav.srcSystem

    @property
    def source_component(self) -> int:
        """Our component id."""
        return self._mav.srcComponent

    def encode(self, msg: MAVLinkMessage) -> bytes:
        """One complete frame for `msg`, advancing the sequence number."""
        signing = self._mav.signing
        if signing.sign_outgoing:
            signing.timestamp = max(signing.timestamp, self._now_ticks())
        frame = msg.pack(self._mav, force_mavlink1=self._force_mavlink1)
        self._mav.seq = (self._mav.seq + 1) % 256
        return bytes(frame)


class Parser:
    """Incremental frame parser that never raises: bad frames are dropped and counted.

    Accepts MAVLink 1 and 2 frames, checks CRCs, skips garbage between frames.
    """

    def __init__(self) -> None:
        self._mav = _dialect.MAVLink(None)
        self._mav.robust_parsing = True
        self.bad_frames = 0
        """Frames or byte runs dropped for a bad prefix, length, CRC or payload."""
        self.unknown_frames = 0
        """Well-formed frames whose message id this dialect does not know (dropped)."""

    def feed(self, data: bytes) -> list[MAVLinkMessage]:
        """Parse more bytes and return the complete, valid messages they finish."""
        try:
            parsed = self._mav.parse_buffer(data)
        except Exception:  # pymavlink raises assorted errors on hostile input
            self.bad_frames += 1
            self._clear()
            return []
        if not parsed:
            return []
        good = []
        for msg in parsed:
            if msg.get_msgId() > _PSEUDO_MSG_ID_MAX:
                good.append(msg)
            elif msg.get_type() == "BAD_DATA":
                self.bad_frames += 1
            else:
                self.unknown_frames += 1
        return good

    def end_datagram(self) -> None:
        """Drop a partial frame left at the end of a datagram (frames never span UDP datagrams)."""
        if self._mav.buf_len() > 0:
            self.bad_frames += 1
            self._clear()

    def _clear(self) -> None:
        self._mav.buf = bytearray()
        self._mav.buf_index = 0
        self._mav.expected_length = _dialect.HEADER_LEN_V1 + 2
