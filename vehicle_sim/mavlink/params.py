"""Parameter microservice: PARAM_REQUEST_LIST / _READ / PARAM_SET -> PARAM_VALUE.

Integers travel PX4-style, bytewise: the int32 bit pattern is carried in the
float field (capability PARAM_ENCODE_BYTEWISE), so 4001 is sent as 5.6e-42 and
MAVSDK, QGC and MAVProxy decode it back. Each parameter keeps its own type; a
PARAM_SET of the wrong type or out of range changes nothing and is answered
with the stored value (MAVSDK then reports WRONG_TYPE / a failed set) plus a
STATUSTEXT naming the reason. An unknown name gets no PARAM_VALUE, as PX4.

PARAM_REQUEST_READ of ``_HASH_CHECK`` is answered, as PX4 answers it, with a
PARAM_VALUE of that name whose UINT32 value (bytewise) is `table_hash`: a CRC-32
over every parameter's name and wire value, so a ground station holding a cached
copy of the table knows without fetching it whether the copy is still current.

PARAM_REQUEST_LIST is answered to the requester alone and streamed from
:meth:`ParamService.on_tick`, at most :data:`LIST_RATE_HZ` PARAM_VALUEs a
second per link shared by its requesters (PX4 spreads the list over its send
loop, a few per iteration). A repeated request restarts the requester's list
rather than adding one, so a flood of requests costs no more than one.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass

from vehicle_sim.autopilot.params import ParamStore, ParamType
from vehicle_sim.mavlink.routing import Out, Sender, reply
from vehicle_sim.mavlink.statustext import StatusTextService
from vehicle_sim.mavlink.wire import Message, mav

#: MAV_PARAM_TYPE values that are integers (UINT8 ... INT64) and travel bytewise.
_INTEGER_TYPES = frozenset(range(1, 9))
#: PARAM_VALUEs per second one link streams for PARAM_REQUEST_LIST (PX4: about 5 per
#: 20-ms send loop on UDP); the whole table then takes ~0.3 s.
LIST_RATE_HZ = 250.0
#: Largest burst after an idle spell, PARAM_VALUEs.
LIST_BURST = 10.0
#: Requesters one link streams to at a time; a new one displaces the oldest.
MAX_LISTS_PER_LINK = 8


@dataclass
class _ListStream:
    """One requester's PARAM_REQUEST_LIST in progress."""

    to: Sender
    next_index: int = 0


@dataclass
class _LinkLists:
    """The lists one link is streaming, and its send allowance (a token bucket)."""

    streams: list[_ListStream]
    tokens: float
    t_s: float


def int32_to_wire(value: int) -> float:
    """The float whose bits are the int32 ``value`` (bytewise encoding)."""
    return struct.unpack("<f", struct.pack("<i", value))[0]


def wire_to_int32(value: float) -> int:
    """The int32 carried bytewise in a float param field."""
    return struct.unpack("<i", struct.pack("<f", value))[0]


#: The pseudo-parameter whose value is the table's hash (PX4's name).
HASH_CHECK = "_HASH_CHECK"


def table_hash(values: list[tuple[str, float, bool]]) -> int:
    """CRC-32 over each (name, value, is_int) in index order: the name's bytes, then the
    value's four wire bytes (int32 or float32, little-endian). groundnav computes the same
    over its cached copy (it cannot import this module)."""
    crc = 0
    for name, value, is_int in values:
        crc = zlib.crc32(name.encode("ascii"), crc)
        crc = zlib.crc32(struct.pack("<i", int(value)) if is_int else struct.pack("<f", value), crc)
    return crc


def _param_id(msg: Message) -> str:
    raw = msg.param_id
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]


class ParamService:
    """Serves a :class:`ParamStore` over MAVLink.

    Args:
        store: the live parameter table (its order is the PARAM index).
        text: shared STATUSTEXT builder.
    """

    def __init__(self, store: ParamStore, text: StatusTextService) -> None:
        self._store = store
        self._text = text
        self._names = list(store)
        self._lists: dict[int, _LinkLists] = {}

    def value_message(self, name: str) -> Message:
        """PARAM_VALUE for one parameter with its type, index and the count."""
        spec = self._store.spec(name)
        value = self._store[name]
        wire = int32_to_wire(int(value)) if spec.type == ParamType.INT32 else float(value)
        return mav.MAVLink_param_value_message(
            name.encode("ascii"), wire, int(spec.type), len(self._names), self._store.index(name)
        )

    def on_message(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        """Handle PARAM_REQUEST_LIST, PARAM_REQUEST_READ or PARAM_SET addressed to us."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            self._start_list(sender, now_s)
            return self.on_tick(now_s)
        if kind == "PARAM_REQUEST_READ":
            return self._on_read(msg, sender)
        if kind == "PARAM_SET":
            return self._on_set(msg)
        return []

    def _start_list(self, sender: Sender, now_s: float) -> None:
        lists = self._lists.get(sender.link)
        if lists is None:
            lists = self._lists[sender.link] = _LinkLists([], LIST_BURST, now_s)
        streams = [s for s in lists.streams if s.to != sender]
        lists.streams = (streams + [_ListStream(sender)])[-MAX_LISTS_PER_LINK:]

    def on_tick(self, now_s: float) -> list[Out]:
        """The next PARAM_VALUEs of the lists in progress, within each link's rate."""
        out: list[Out] = []
        for link, lists in list(self._lists.items()):
            lists.tokens = min(LIST_BURST, lists.tokens + (now_s - lists.t_s) * LIST_RATE_HZ)
            lists.t_s = now_s
            while lists.streams and lists.tokens >= 1.0:
                stream = lists.streams.pop(0)  # round robin over the requesters
                out.append(reply(self.value_message(self._names[stream.next_index]), stream.to))
                lists.tokens -= 1.0
                stream.next_index += 1
                if stream.next_index < len(self._names):
                    lists.streams.append(stream)
            if not lists.streams:
                del self._lists[link]
        return out

    def _on_read(self, msg: Message, sender: Sender) -> list[Out]:
        if msg.param_index == -1 and _param_id(msg) == HASH_CHECK:
            return [reply(self._hash_message(), sender)]
        if msg.param_index == -1:
            name = _param_id(msg)
            return [reply(self.value_message(name), sender)] if name in self._store else []
        if 0 <= msg.param_index < len(self._names):
            return [reply(self.value_message(self._names[msg.param_index]), sender)]
        return []

    def _hash_message(self) -> Message:
        values = [(n, self._store[n], self._store.spec(n).type == ParamType.INT32) for n in self._names]
        wire = struct.unpack("<f", struct.pack("<I", table_hash(values)))[0]
        return mav.MAVLink_param_value_message(
            HASH_CHECK.encode("ascii"), wire, mav.MAV_PARAM_TYPE_UINT32, len(self._names), 65535
        )

    def _on_set(self, msg: Message) -> list[Out]:
        name = _param_id(msg)
        if name not in self._store:
            return self._warn(f"PARAM_SET: unknown parameter {name!r}")
        spec = self._store.spec(name)
        if msg.param_type in _INTEGER_TYPES:
            if spec.type != ParamType.INT32:
                return self._refuse(name, f"{name} is REAL32, got an integer type")
            value: float = wire_to_int32(msg.param_value)
        elif msg.param_type == mav.MAV_PARAM_TYPE_REAL32:
            if spec.type != ParamType.REAL32:
                return self._refuse(name, f"{name} is INT32, got REAL32")
            value = msg.param_value
        else:
            return self._refuse(name, f"{name}: unsupported param type {msg.param_type}")
        if not math.isfinite(value):
            return self._refuse(name, f"{name}: value is not finite")
        result = self._store.set(name, value)
        if not result.ok:
            return self._refuse(name, result.reason)
        return [Out(self.value_message(name), broadcast=True)]

    def _refuse(self, name: str, reason: str) -> list[Out]:
        return [Out(self.value_message(name), broadcast=True)] + self._warn(reason)

    def _warn(self, text: str) -> list[Out]:
        return [Out(m, broadcast=True) for m in self._text.build(mav.MAV_SEVERITY_WARNING, text)]
