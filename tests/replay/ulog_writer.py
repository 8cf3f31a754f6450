"""A minimal ULog writer for crafting test logs (header, formats, params, data)."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence

_STRUCT = {
    "int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
    "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
    "bool": "?", "char": "c",
}


def _message(msg_type: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(msg_type)) + payload


class ULogWriter:
    """Build a ULog file in memory: definitions first, then data messages in call order."""

    def __init__(self, start_us: int = 0) -> None:
        self._header = b"ULog\x01\x12\x35\x01" + struct.pack("<Q", start_us)
        self._definitions = bytearray()
        self._data = bytearray()
        self._topics: dict[tuple[str, int], tuple[int, list[tuple[str, str]]]] = {}
        self._formats: set[str] = set()

    def param(self, name: str, value: float | int) -> None:
        """Add an initial parameter (int -> int32_t, float -> float)."""
        if isinstance(value, int):
            key, packed = f"int32_t {name}", struct.pack("<i", value)
        else:
            key, packed = f"float {name}", struct.pack("<f", value)
        self._definitions += _message("P", bytes([len(key)]) + key.encode() + packed)

    def topic(self, name: str, fields: Sequence[tuple[str, str]], multi_id: int = 0) -> None:
        """Declare a topic; `fields` are (type, name) after the implicit uint64_t timestamp.

        Array fields are written as ("float[3]", "gyro_rad").
        """
        all_fields = [("uint64_t", "timestamp"), *fields]
        if name not in self._formats:
            text = f"{name}:" + "".join(f"{t} {n};" for t, n in all_fields)
            self._definitions += _message("F", text.encode())
            self._formats.add(name)
        msg_id = len(self._topics)
        self._topics[(name, multi_id)] = (msg_id, all_fields)
        self._data += _message("A", struct.pack("<BH", multi_id, msg_id) + name.encode())

    def write(self, name: str, values: Mapping[str, object], multi_id: int = 0) -> None:
        """Append one data message; arrays as sequences, missing fields as zero."""
        msg_id, fields = self._topics[(name, multi_id)]
        payload = bytearray(struct.pack("<H", msg_id))
        for type_str, field in fields:
            base, _, count = type_str.partition("[")
            code = _STRUCT[base]
            value = values.get(field)
            if count:
                n = int(count.rstrip("]"))
                seq = [0] * n if value is None else [float(v) for v in value]
                if code not in "fd":
                    seq = [int(v) for v in seq]
                payload += struct.pack(f"<{n}{code}", *seq)
            else:
                payload += struct.pack(f"<{code}", 0 if value is None else value)
        self._data += _message("D", bytes(payload))

    def to_bytes(self) -> bytes:
        """The whole file."""
        return self._header + bytes(self._definitions) + bytes(self._data)
