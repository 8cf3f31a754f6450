"""A MAVLink component id of its own for each ground-station process on this machine.

Two groundnav processes talking to one vehicle with the same system and component
id look like one client to it: their mission transfers merge. MAVLink lets a
component take any free id (ids name components, not types), so each process
claims one with a lock file: the configured id (190, MAV_COMP_ID_MISSIONPLANNER,
as QGC) when it is free, else the first free MAV_COMP_ID_USER id (25-99, less 68,
TELEMETRY_RADIO). The lock is an ``flock`` held while the station is open, so a
crashed process frees its id. Processes on other machines cannot be coordinated
this way; there the vehicle tells them apart by their address.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: no claims, the configured id is used as is
    fcntl = None  # type: ignore[assignment]

#: MAV_COMP_ID_USER1..USER75, less MAV_COMP_ID_TELEMETRY_RADIO (68).
SPARE_COMPONENT_IDS = tuple(c for c in range(25, 100) if c != 68)


def default_lock_dir() -> Path:
    """A per-user directory for the claims (``$XDG_RUNTIME_DIR`` or the temp dir)."""
    base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
    return Path(base) / f"groundnav-{os.getuid()}"


class ComponentClaim:
    """The component id this process uses; :meth:`release` (or exit) frees it.

    Attributes:
        component_id: the id to send with.
        claimed: False when no lock could be taken (the id may be shared).
    """

    def __init__(self, component_id: int, fd: int | None) -> None:
        self.component_id = component_id
        self.claimed = fd is not None
        self._fd = fd

    def release(self) -> None:
        """Free the id for other processes (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def _private_dir(path: Path) -> bool:
    """Create ``path`` 0700 if absent; True only if it is our own real directory."""
    try:
        path.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def _lock(directory: Path, component_id: int) -> int | None:
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(directory / f"component-{component_id}.lock", flags, 0o600)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def claim_component(preferred: int, lock_dir: Path | None = None) -> ComponentClaim:
    """Claim ``preferred`` or, if another process holds it, a free spare id.

    Args:
        preferred: the configured component id.
        lock_dir: where the claims live (default `default_lock_dir`).

    Returns:
        The claim; unclaimed with ``preferred`` when locks are unavailable or
        every id is taken.
    """
    if fcntl is None:
        return ComponentClaim(preferred, None)
    directory = default_lock_dir() if lock_dir is None else lock_dir
    if not _private_dir(directory):
        return ComponentClaim(preferred, None)
    for component_id in (preferred, *(c for c in SPARE_COMPONENT_IDS if c != preferred)):
        fd = _lock(directory, component_id)
        if fd is not None:
            return ComponentClaim(component_id, fd)
    return ComponentClaim(preferred, None)
