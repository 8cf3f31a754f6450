"""Per-vehicle cache of parameter metadata, keyed by the vehicle's UID and firmware version.

QGC keeps what it fetched from a vehicle under the vehicle's identity so a reconnect
need not fetch it again; groundnav does the same for the parameter metadata (the
FTP transfer), keyed by AUTOPILOT_VERSION's ``uid`` and ``flight_sw_version``: a new
firmware may change ranges, so it gets a new entry. The cache lives in
``$GROUNDNAV_CACHE_DIR``, else ``$XDG_CACHE_HOME/groundnav``, else
``~/.cache/groundnav``; entries are written atomically and read bounded, and a
corrupt entry is ignored (fetched again), never trusted.
"""

from __future__ import annotations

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


def vehicle_key(uid: int, flight_sw_version: int) -> str | None:
    """The cache key of a vehicle, or None when it reports no UID (then nothing is cached)."""
    if uid == 0:
        return None
    return f"{uid & (2**64 - 1):016x}-{flight_sw_version & 0xFFFFFFFF:08x}"


class MetadataCache:
    """Parameter metadata on disk, one JSON file per vehicle key.

    Args:
        directory: the cache directory (created on the first store).
    """

    def __init__(self, directory: Path | None = None) -> None:
        self.directory = directory or default_cache_dir()

    def _path(self, key: str) -> Path:
        return self.directory / f"{key}.parameters.json"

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
