"""Per-vehicle cache of parameter metadata and values, keyed by the vehicle's UID, firmware version
and metadata CRC.

QGC keeps what it fetched from a vehicle under the vehicle's identity so a reconnect
need not fetch it again; groundnav does the same for the parameter metadata (the
FTP transfer) and the last values seen, keyed by AUTOPILOT_VERSION's ``uid`` and
``flight_sw_version``: a new firmware may change ranges, so it gets a new entry; and, when
the vehicle announces one in COMPONENT_METADATA, the general metadata file's CRC32 (as
QGC caches by it), so metadata changed under the same firmware is fetched again.
Cached values are used only when the vehicle's ``_HASH_CHECK`` equals their hash
(`groundnav.protocol.param_fetch`), so a value changed meanwhile is never shown stale. The cache lives in
``$GROUNDNAV_CACHE_DIR``, else ``$XDG_CACHE_HOME/groundnav``, else
``~/.cache/groundnav``; entries are written atomically and read bounded, and a
corrupt entry is ignored (fetched again), never trusted.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from groundnav.formats.errors import FileFormatError
from groundnav.formats.files import check_structure, read_text, write_text_atomic
from groundnav.model.param_meta import MAX_JSON_BYTES, MetadataError, ParamMeta, parse_metadata


def default_cache_dir() -> Path:
    """Where the cache lives unless told (see the module docstring)."""
    explicit = os.environ.get("GROUNDNAV_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "groundnav"


def vehicle_key(uid: int, flight_sw_version: int, metadata_crc: int = 0) -> str | None:
    """The cache key of a vehicle, or None when it reports no UID (then nothing is cached).

    Args:
        uid, flight_sw_version: from AUTOPILOT_VERSION.
        metadata_crc: COMPONENT_METADATA's ``file_crc`` (0: not announced, not part of the key).
    """
    if uid == 0:
        return None
    crc = f"-{metadata_crc & 0xFFFFFFFF:08x}" if metadata_crc else ""
    return f"{uid & (2**64 - 1):016x}-{flight_sw_version & 0xFFFFFFFF:08x}{crc}"


class ParamCache:
    """Parameter metadata and values on disk, two JSON files per vehicle key.

    Args:
        directory: the cache directory (created on the first store).
    """

    def __init__(self, directory: Path | None = None) -> None:
        self.directory = directory or default_cache_dir()

    def _path(self, key: str, kind: str = "parameters") -> Path:
        return self.directory / f"{key}.{kind}.json"

    def load(self, key: str) -> dict[str, ParamMeta] | None:
        """The cached metadata of `key`, or None when absent or unreadable."""
        try:
            path = self._path(key)
            text = read_text(path, MAX_JSON_BYTES)
            check_structure(text, str(path), "json")
            return parse_metadata(text.encode())
        except (OSError, FileFormatError, MetadataError):
            return None

    def store(self, key: str, json_text: str) -> None:
        """Keep the metadata document (decompressed JSON) of `key`.

        Raises:
            OSError: the directory cannot be created or written.
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self._path(key), json_text)

    def load_values(self, key: str) -> list[tuple[str, float, bool]] | None:
        """The cached (name, value, is_int) of `key` in index order, or None when absent or unreadable."""
        path = self._path(key, "values")
        try:
            text = read_text(path, MAX_JSON_BYTES)
            check_structure(text, str(path), "json")
            rows = json.loads(text)["values"]
            out = [(str(n), float(v), bool(i)) for n, v, i in rows]
        except (OSError, FileFormatError, ValueError, KeyError, TypeError):
            return None
        return out if all(math.isfinite(v) and 0 < len(n) <= 16 for n, v, _ in out) else None

    def store_values(self, key: str, values: list[tuple[str, float, bool]]) -> None:
        """Keep the (name, value, is_int) of `key`, in index order.

        Raises:
            OSError: the directory cannot be created or written.
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self._path(key, "values"), json.dumps({"values": [list(v) for v in values]}))
