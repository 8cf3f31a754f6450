"""QGC WPL 110 text missions (`.waypoints`, `.txt`, `.mission`), read and written.

Each line after the `QGC WPL 110` header holds 12 fields: index, current, frame,
command, param1..param4, lat/x, lon/y, alt/z, autocontinue. Row 0 is the planned home
(the ArduPilot convention QGC and Mission Planner follow): it is read into
`Mission.planned_home`, never becomes an item, and is written back as row 0. A
`QGC WPL 120` file (old QGC, no home row) is read with every row as an item.

Reading splits on any whitespace, accepts CRLF and skips blank and `#` lines (as
pymavlink does); writing uses tabs and LF, no comments, and the shortest decimal that
reads back to the same float, so a round trip is lossless. With no planned home the
row-0 placeholder `0 1 0 16 0 0 0 0 0 0 0 1` is written, and read back as "no home".
DO_JUMP targets are file row numbers (home = row 0) in the file and item indices in
the model.
"""

from __future__ import annotations

import os

from groundnav.formats.files import check_structure, write_text_atomic
from groundnav.formats.common import format_number, map_jump_targets, read_and_parse
from groundnav.formats.errors import FileFormatError
from groundnav.model.mission import MavCmd, Mission, MissionItem

HEADER_110 = "QGC WPL 110"
HEADER_120 = "QGC WPL 120"
_FIELDS = (
    "index",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "lat/x",
    "lon/y",
    "alt/z",
    "autocontinue",
)
#: Row 0 written when the mission has no planned home; read back as None.
_NO_HOME = MissionItem(command=MavCmd.NAV_WAYPOINT, frame=0, current=True, autocontinue=True)


def parse_waypoints(text: str, source: str = "<text>") -> Mission:
    """Parse QGC WPL 110 (or 120) text.

    Args:
        text: The file contents.
        source: Name used in error messages.

    Returns:
        The mission: row 0 as planned home (110), the other rows as items.

    Raises:
        FileFormatError: Bad header, field count, number or index order; names the
            line.
    """
    check_structure(text, source, "text")
    lines = text.removeprefix("\ufeff").splitlines()
    header_line = 0
    for header_line, raw in enumerate(lines, start=1):
        if raw.strip() and not raw.lstrip().startswith("#"):
            break
    else:
        raise FileFormatError(source, "empty file: expected a 'QGC WPL 110' or 'QGC WPL 120' header", line=1)
    header = " ".join(lines[header_line - 1].split())
    if header not in (HEADER_110, HEADER_120):
        raise FileFormatError(
            source, f"expected header 'QGC WPL 110' or 'QGC WPL 120', found {header[:40]!r}", line=header_line
        )
    has_home_row = header == HEADER_110

    rows: list[MissionItem] = []
    for line_no, raw in enumerate(lines[header_line:], start=header_line + 1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        rows.append(_parse_row(stripped, len(rows), source, line_no))

    home: MissionItem | None = None
    if has_home_row and rows:
        home = None if rows[0] == _NO_HOME else rows[0]
        rows = rows[1:]
    items = map_jump_targets(rows, lambda row: row - 1) if has_home_row else tuple(rows)
    return Mission(items=items, planned_home=home)


def format_waypoints(mission: Mission) -> str:
    """Render a mission as QGC WPL 110 text (tabs, LF).

    Args:
        mission: The mission; its geofence and rally points are not part of this format.

    Returns:
        The file contents, header and row 0 (planned home) first.
    """
    out = [HEADER_110]
    out.append(_format_row(0, mission.planned_home or _NO_HOME))
    for index, item in enumerate(map_jump_targets(mission.items, lambda item_index: item_index + 1)):
        out.append(_format_row(index + 1, item))
    return "\n".join(out) + "\n"


def read_waypoints(path: str | os.PathLike[str]) -> Mission:
    """Read a QGC WPL file.

    Args:
        path: The file.

    Returns:
        The mission.

    Raises:
        FileFormatError: The file is malformed (names the line) or not UTF-8 text.
        OSError: The file cannot be read.
    """
    return read_and_parse(path, parse_waypoints)


def write_waypoints(mission: Mission, path: str | os.PathLike[str]) -> None:
    """Write a QGC WPL 110 file atomically.

    Args:
        mission: The mission.
        path: The file to create or replace.

    Raises:
        ValueError: The mission carries a geofence or rally points, which this format
            cannot hold (save as `.plan`).
        OSError: The file could not be written; an existing file is unchanged.
    """
    if mission.fence is not None or mission.rally is not None:
        raise ValueError(
            f"{path}: the mission has a geofence or rally points, which QGC WPL 110 "
            "cannot hold; save it as .plan"
        )
    write_text_atomic(path, format_waypoints(mission))


def _parse_row(text: str, expected_index: int, source: str, line_no: int) -> MissionItem:
    fields = text.split()
    if len(fields) != len(_FIELDS):
        raise FileFormatError(
            source, f"expected {len(_FIELDS)} fields, found {len(fields)}", line=line_no
        )
    ints = {}
    for pos in (0, 1, 2, 3, 11):
        try:
            ints[pos] = int(fields[pos])
        except ValueError:
            raise FileFormatError(
                source,
                f"field {pos + 1} ({_FIELDS[pos]}) {fields[pos][:20]!r} is not an integer",
                line=line_no,
            ) from None
    floats = []
    for pos in range(4, 11):
        try:
            floats.append(float(fields[pos]))
        except ValueError:
            raise FileFormatError(
                source,
                f"field {pos + 1} ({_FIELDS[pos]}) {fields[pos][:20]!r} is not a number",
                line=line_no,
            ) from None
    if ints[0] != expected_index:
        raise FileFormatError(
            source, f"index {ints[0]} out of order, expected {expected_index}", line=line_no
        )
    for pos in (1, 11):
        if ints[pos] not in (0, 1):
            raise FileFormatError(
                source, f"field {pos + 1} ({_FIELDS[pos]}) must be 0 or 1", line=line_no
            )
    if not 0 <= ints[2] <= 255 or not 0 <= ints[3] <= 65535:
        raise FileFormatError(
            source, "frame must be 0..255 and command 0..65535", line=line_no
        )
    return MissionItem.from_params(
        ints[3], ints[2], floats, current=bool(ints[1]), autocontinue=bool(ints[11])
    )


def _format_row(index: int, item: MissionItem) -> str:
    fields = [str(index), str(int(item.current)), str(int(item.frame)), str(int(item.command))]
    fields.extend(format_number(v) for v in item.params)
    fields.append(str(int(item.autocontinue)))
    return "\t".join(fields)

