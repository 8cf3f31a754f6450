"""Telemetry logs (``.tlog``): every MAVLink frame in and out, timestamped.

The format is the one mavutil, MAVProxy and QGroundControl write: for each
frame an 8-byte big-endian count of microseconds since the Unix epoch, then the
raw frame. The two low bits of the timestamp carry the link number in
mavutil's reader; we always write link 0. Files are named
``YYYYmmdd-HHMMSS-<command>.tlog`` in the log directory (``logs/`` under the
current directory by default), like MAVProxy writes its log where it runs. A log is
created exclusively, never opened over another: when two commands start in the same
second the second gets ``...-<command>-2.tlog``.
"""

from __future__ import annotations

import re
import struct
import threading
import time
from pathlib import Path

from groundnav.formats.files import MAX_LOG_BYTES, read_bytes

_TIMESTAMP = struct.Struct(">Q")
_LINK_BITS = 3


def tlog_path(log_dir: Path, command: str, t_unix_s: float | None = None) -> Path:
    """The log file name for a session started now (or at `t_unix_s`).

    Args:
        log_dir: directory for logs.
        command: the command or screen recording (``status``, ``mission-upload``, ``ui``).
        t_unix_s: start time, seconds since the epoch (local time in the name).
    """
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if t_unix_s is None else t_unix_s))
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "-", command).strip("-") or "session"
    return Path(log_dir) / f"{stamp}-{safe}.tlog"


#: Names tried (``name.tlog``, ``name-2.tlog``, ...) before giving up.
_MAX_NAME_TRIES = 1000


class TlogWriter:
    """Appends timestamped frames to a ``.tlog`` file; safe to call from several threads."""

    def __init__(self, path: Path) -> None:
        """Create a new file at `path` (and its directory), or at ``<stem>-N.tlog`` if taken.

        Attributes:
            path: the file actually created.

        Raises:
            OSError: the file cannot be created.
        """
        wanted = Path(path)
        wanted.parent.mkdir(parents=True, exist_ok=True)
        for n in range(1, _MAX_NAME_TRIES + 1):
            self.path = wanted if n == 1 else wanted.with_name(f"{wanted.stem}-{n}{wanted.suffix}")
            try:
                self._file = open(self.path, "xb")  # noqa: SIM115 - closed by close()
                break
            except FileExistsError:
                continue
        else:
            raise FileExistsError(f"{wanted}: this name and {_MAX_NAME_TRIES - 1} numbered ones are taken")
        self._lock = threading.Lock()
        self.frames_written = 0

    def write(self, frame: bytes, t_unix_s: float | None = None) -> None:
        """Record one frame received or sent at `t_unix_s` (now if None)."""
        usec = int((time.time() if t_unix_s is None else t_unix_s) * 1e6) & ~_LINK_BITS
        with self._lock:
            if self._file.closed:
                return
            self._file.write(_TIMESTAMP.pack(usec) + frame)
            self.frames_written += 1

    def flush(self) -> None:
        """Push buffered frames to the file."""
        with self._lock:
            if not self._file.closed:
                self._file.flush()

    def close(self) -> None:
        """Flush and close; later writes are ignored."""
        with self._lock:
            self._file.close()


def read_tlog(path: Path) -> list[tuple[float, bytes]]:
    """(t_unix_s, frame) pairs of a tlog written by `TlogWriter`, for checks and replay.

    Frames are delimited by their MAVLink length byte; a truncated tail is ignored.
    """
    data = read_bytes(path, MAX_LOG_BYTES)
    out = []
    i = 0
    while i + 8 + 3 <= len(data):
        (usec,) = _TIMESTAMP.unpack_from(data, i)
        start = i + 8
        magic, length = data[start], data[start + 1]
        if magic == 0xFD:
            signed = data[start + 2] & 0x01
            size = 10 + length + 2 + (13 if signed else 0)
        elif magic == 0xFE:
            size = 6 + length + 2
        else:
            break
        if start + size > len(data):
            break
        out.append(((usec & ~_LINK_BITS) * 1e-6, data[start : start + size]))
        i = start + size
    return out
