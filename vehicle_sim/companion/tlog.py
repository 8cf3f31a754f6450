"""Read a telemetry log (``.tlog``): 8-byte big-endian microseconds since the epoch, then one frame.

The format mavutil, MAVProxy, QGroundControl and groundnav write. Frame lengths
come from the MAVLink header (v1 ``0xFE``, v2 ``0xFD`` with its signature
flag), never trusted beyond the file's end; a damaged record is counted and
the reader resynchronises on the next plausible record.
"""

from __future__ import annotations

import struct
from pathlib import Path

from vehicle_sim.files import MAX_LOG_BYTES, UnreadableFile, read_bytes
from vehicle_sim.mavlink.wire import Decoder, Message

_TS = struct.Struct(">Q")
_V1, _V2 = 0xFE, 0xFD


class TlogError(Exception):
    """The file cannot be read as a tlog; the message says why."""


def frame_length(data: bytes, at: int) -> int | None:
    """Length of the MAVLink frame starting at `at`, or None when no frame starts there."""
    if at + 3 > len(data):
        return None
    stx, n = data[at], data[at + 1]
    if stx == _V1:
        return 8 + n
    if stx == _V2:
        return 12 + n + (13 if data[at + 2] & 0x01 else 0)
    return None


def read_tlog(path: str | Path) -> tuple[list[tuple[float, Message]], int]:
    """Every decodable message of a tlog, with its record time.

    Returns:
        ([(t_unix_s, message), ...] in file order, records that could not be decoded).

    Raises:
        TlogError: missing, unreadable, too large, or holding no MAVLink record.
    """
    path = Path(path)
    try:
        data = read_bytes(path, MAX_LOG_BYTES)
    except UnreadableFile as exc:
        raise TlogError(str(exc)) from None
    except FileNotFoundError:
        raise TlogError(f"{path}: no such file") from None
    except OSError as exc:
        raise TlogError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    records, skipped = _records(data)
    decoder = Decoder()
    msgs = []
    for t_us, frame in records:
        for msg in decoder.decode_datagram(frame):
            msgs.append((t_us * 1e-6, msg))
    if not msgs:
        raise TlogError(f"{path.name}: no MAVLink messages (not a .tlog: 8-byte timestamp + frame records)")
    bad = decoder.stats.frames_bad + skipped
    return msgs, bad


def _records(data: bytes) -> tuple[list[tuple[int, bytes]], int]:
    """((timestamp us, frame bytes) of each record, bytes skipped because no record started there)."""
    out, skipped = [], 0
    at, end = 0, len(data)
    while at + _TS.size < end:
        n = frame_length(data, at + _TS.size)
        if n is None or at + _TS.size + n > end:
            at += 1
            skipped += 1
            continue
        start = at + _TS.size
        out.append((_TS.unpack_from(data, at)[0] >> 2 << 2, data[start:start + n]))
        at = start + n
    return out, skipped
