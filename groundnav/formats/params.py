"""Parameter files: read QGC `.params`, Mission Planner `.param` and MAVProxy layouts; write QGC's or MAVProxy's.

Accepted lines (``#`` starts a comment, blank lines are skipped):
``VEHICLE COMPONENT NAME VALUE TYPE`` (QGC, tabs or spaces), ``NAME,VALUE`` (Mission
Planner) and ``NAME VALUE`` (MAVProxy). A file whose name ends in ``.parm`` is written
as MAVProxy's ``param save`` writes it (``NAME VALUE``, space-padded); any other name
gets QGC's tab-separated five columns, which QGC, MAVProxy and Mission Planner all read.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from groundnav.formats.errors import FileFormatError
from groundnav.formats.files import MAX_SETTINGS_BYTES, check_structure, read_text, write_text_atomic

#: MAV_PARAM_TYPE values written for integer and float parameters.
PARAM_TYPE_INT32 = 6
PARAM_TYPE_REAL32 = 9
_NAME_MAX = 16


class ParamFileError(ValueError):
    """A malformed parameter file; the message names the file and line."""


@dataclass(frozen=True)
class ParamEntry:
    """One parameter value from a file."""

    name: str
    value: float


def parse_params(text: str, source: str = "<text>") -> tuple[ParamEntry, ...]:
    """Parse parameter-file text.

    Raises:
        ParamFileError: A line with no name/value, a bad number or a duplicate name.
    """
    entries: dict[str, ParamEntry] = {}
    for line_no, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.replace(",", " ").split()
        if len(words) == 5:
            name, value_text = words[2], words[3]
        elif len(words) == 2:
            name, value_text = words
        else:
            raise ParamFileError(f"{source}:{line_no}: expected NAME VALUE, NAME,VALUE or 5 QGC columns, got {raw.strip()!r}")
        if len(name) > _NAME_MAX:
            raise ParamFileError(f"{source}:{line_no}: parameter name {name!r} is longer than {_NAME_MAX} characters")
        try:
            value = float(value_text)
        except ValueError:
            raise ParamFileError(f"{source}:{line_no}: value {value_text!r} of {name} is not a number") from None
        if not math.isfinite(value):
            raise ParamFileError(f"{source}:{line_no}: value of {name} must be finite")
        if name in entries:
            raise ParamFileError(f"{source}:{line_no}: {name} appears twice")
        entries[name] = ParamEntry(name, value)
    return tuple(entries.values())


def read_params(path: str | os.PathLike[str]) -> tuple[ParamEntry, ...]:
    """Read a parameter file.

    Raises:
        ParamFileError: Not a regular file, too large, not UTF-8, or malformed content
            (names the line).
        OSError: The file cannot be read.
    """
    try:
        text = read_text(path, MAX_SETTINGS_BYTES)
        check_structure(text, str(path), "text")
    except FileFormatError as exc:
        raise ParamFileError(str(exc)) from None
    return parse_params(text, str(path))


def format_params(values: list[tuple[str, float, bool]], sysid: int = 1, compid: int = 1) -> str:
    """QGC `.params` text for (name, value, is_int) triples, sorted by name."""
    lines = ["# Onboard parameters for vehicle {sysid}".format(sysid=sysid), "#", "# Vehicle-Id Component-Id Name Value Type"]
    for name, value, is_int in sorted(values):
        text = str(int(value)) if is_int else repr(float(value))
        lines.append(f"{sysid}\t{compid}\t{name}\t{text}\t{PARAM_TYPE_INT32 if is_int else PARAM_TYPE_REAL32}")
    return "\n".join(lines) + "\n"


def format_parm(values: list[tuple[str, float, bool]]) -> str:
    """MAVProxy `.parm` text (``NAME VALUE`` lines, name padded to 16) for (name, value, is_int), sorted."""
    lines = []
    for name, value, is_int in sorted(values):
        lines.append(f"{name:<16} {int(value) if is_int else repr(float(value))}")
    return "\n".join(lines) + "\n"


def write_params(path: str | os.PathLike[str], values: list[tuple[str, float, bool]], sysid: int = 1, compid: int = 1) -> None:
    """Write a parameter file atomically: MAVProxy's layout for ``*.parm``, else QGC's `.params`."""
    text = format_parm(values) if str(path).lower().endswith(".parm") else format_params(values, sysid, compid)
    write_text_atomic(path, text)
