"""A minimal ArduPilot DataFlash writer for crafting test logs: FMT messages, then data."""

from __future__ import annotations

import struct

_CHARS = {
    "b": ("b", 1.0), "B": ("B", 1.0), "h": ("h", 1.0), "H": ("H", 1.0), "i": ("i", 1.0),
    "I": ("I", 1.0), "f": ("f", 1.0), "d": ("d", 1.0), "n": ("4s", None), "N": ("16s", None),
    "Z": ("64s", None), "c": ("h", 100.0), "C": ("H", 100.0), "e": ("i", 100.0),
    "E": ("I", 100.0), "L": ("i", 1e7), "M": ("B", 1.0), "q": ("q", 1.0), "Q": ("Q", 1.0),
}
_HEAD = b"\xa3\x95"
_FMT_ID = 0x80


class DataFlashWriter:
    """Build a DataFlash log in memory; values are given in physical units."""

    def __init__(self) -> None:
        self._out = bytearray()
        self._types: dict[str, tuple[int, str, list[str]]] = {}
        self.define("FMT", "BBnNZ", "Type,Length,Name,Format,Columns", type_id=_FMT_ID)

    def define(self, name: str, fmt: str, columns: str, type_id: int | None = None) -> None:
        """Write the FMT message for a message type."""
        if type_id is None:
            type_id = 0x81 + len(self._types)
        length = 3 + struct.calcsize("<" + "".join(_CHARS[c][0] for c in fmt))
        self._types[name] = (type_id, fmt, columns.split(","))
        self._out += _HEAD + bytes([_FMT_ID]) + struct.pack(
            "<BB4s16s64s", type_id, length, name.encode(), fmt.encode(), columns.encode()
        )

    def write(self, name: str, **values: object) -> None:
        """Append one message; scaled format chars (c, e, L, ...) take physical values."""
        type_id, fmt, columns = self._types[name]
        packed = bytearray(_HEAD + bytes([type_id]))
        for char, column in zip(fmt, columns):
            code, scale = _CHARS[char]
            value = values.get(column, 0)
            if scale is None:
                packed += struct.pack("<" + code, str(value or "").encode())
            elif code in "fd":
                packed += struct.pack("<" + code, float(value))
            else:
                packed += struct.pack("<" + code, int(round(float(value) * scale)))
        self._out += packed

    def to_bytes(self) -> bytes:
        """The whole file."""
        return bytes(self._out)
