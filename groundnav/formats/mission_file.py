"""Load and save a mission file, choosing the format by extension.

`.plan` is QGroundControl JSON; `.waypoints`, `.txt` and `.mission` are QGC WPL 110
text. Loading returns a complete `Mission` or raises, never half a mission; saving
replaces the file atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

from groundnav.formats.errors import FileFormatError
from groundnav.formats.plan import read_plan, write_plan
from groundnav.formats.waypoints import read_waypoints, write_waypoints
from groundnav.model.mission import Mission

#: Extensions read and written as QGC WPL 110.
WPL_EXTENSIONS = (".waypoints", ".txt", ".mission")
PLAN_EXTENSIONS = (".plan",)
MISSION_EXTENSIONS = PLAN_EXTENSIONS + WPL_EXTENSIONS


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read a mission file (`.plan`, `.waypoints`, `.txt`, `.mission`).

    Args:
        path: The file.

    Returns:
        The mission; meaning is not checked here (see `model.mission.find_problems`).

    Raises:
        FileFormatError: Unknown extension, or a malformed file (names the line or
            JSON path).
        OSError: The file cannot be read.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in PLAN_EXTENSIONS:
        return read_plan(p)
    if suffix in WPL_EXTENSIONS:
        return read_waypoints(p)
    raise FileFormatError(str(p), _unknown_extension(suffix))


def save_mission(mission: Mission, path: str | os.PathLike[str]) -> None:
    """Write a mission file atomically, in the format its extension names.

    Args:
        mission: The mission.
        path: The file to create or replace.

    Raises:
        ValueError: Unknown extension, or a WPL file asked to hold a geofence or
            rally points.
        OSError: The file could not be written; an existing file is unchanged.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in PLAN_EXTENSIONS:
        write_plan(mission, p)
    elif suffix in WPL_EXTENSIONS:
        write_waypoints(mission, p)
    else:
        raise ValueError(f"{p}: {_unknown_extension(suffix)}")


def _unknown_extension(suffix: str) -> str:
    known = ", ".join(MISSION_EXTENSIONS)
    return f"unknown mission file extension {suffix or '(none)'!r}; expected one of {known}"
