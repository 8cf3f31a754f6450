"""Hostile MAVLink input for the fuzz suites of both receive paths (vehicle and groundnav).

Three kinds, from least to most structured: random datagrams (noise, half of it
starting with a MAVLink magic byte), CRC-valid MAVLink 2 frames of any message type
with random payload bytes, and hypothesis strategies that build a message of a named
type field by field (NaN, inf, extreme integers, arbitrary text bytes).
"""

from __future__ import annotations

import random
import struct
from collections.abc import Iterator
from typing import Any

from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

MESSAGE_IDS = tuple(sorted(mavlink.mavlink_map))

_INT_RANGES = {
    "uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1),
}  # fmt: skip


def framed(msg_id: int, payload: bytes, sysid: int, compid: int, seq: int = 0) -> bytes:
    """A MAVLink 2 frame with a correct CRC around an arbitrary payload."""
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq & 0xFF, sysid, compid,
                         msg_id & 0xFFFF, msg_id >> 16)  # fmt: skip
    crc = mavlink.x25crc(header[1:] + payload)
    crc.accumulate(bytes([mavlink.mavlink_map[msg_id].crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def random_datagrams(rng: random.Random, count: int) -> Iterator[bytes]:
    """Noise datagrams of 1-300 bytes; half start with 0xFD or 0xFE."""
    for _ in range(count):
        data = rng.randbytes(rng.randrange(1, 300))
        yield (rng.choice(b"\xfd\xfe").to_bytes(1, "little") + data) if rng.random() < 0.5 else data


def random_valid_frames(rng: random.Random, count: int, sysids: tuple[int, ...] = (1,)) -> Iterator[bytes]:
    """CRC-valid frames of random message types (all of the common dialect) and payloads."""
    for seq in range(count):
        msg_id = rng.choice(MESSAGE_IDS)
        size = mavlink.mavlink_map[msg_id].unpacker.size
        payload = rng.randbytes(rng.randint(1, size))
        yield framed(msg_id, payload, rng.choice(sysids), rng.randrange(256), seq)


def _field(type_name: str, length: int) -> st.SearchStrategy[Any]:
    if type_name == "char":
        return st.binary(max_size=length)
    if type_name in ("float", "double"):
        one = st.floats(width=32 if type_name == "float" else 64, allow_nan=True, allow_infinity=True)
    else:
        lo, hi = _INT_RANGES[type_name]
        one = st.one_of(st.sampled_from((lo, hi, 0, 1)), st.integers(lo, hi))
    return st.lists(one, min_size=length, max_size=length) if length else one


def _fixed(value: Any) -> st.SearchStrategy[Any]:
    return value if isinstance(value, st.SearchStrategy) else st.just(value)


def message(name: str, **fixed: Any) -> st.SearchStrategy[Any]:
    """A pymavlink message of type `name` with every field drawn, except those in `fixed`
    (a value, or a strategy to draw that field from)."""
    cls = getattr(mavlink, f"MAVLink_{name.lower()}_message")
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # array_lengths is in wire order
    fields = {
        field: _fixed(fixed[field]) if field in fixed else _field(type_name, lengths[field])
        for field, type_name in zip(cls.fieldnames, cls.fieldtypes)
    }
    return st.fixed_dictionaries(fields).map(lambda values: cls(**values))
