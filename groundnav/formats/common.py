"""What the mission file formats share: reading UTF-8 text, DO_JUMP targets, number text.

Both `.plan` and `.waypoints` store a DO_JUMP target as something other than the item
index the model uses (a `doJumpId`, a file row number); `map_jump_targets` is the one
place that rewrites those targets, in either direction.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import TypeVar

from groundnav.formats.files import MAX_MISSION_BYTES, read_text
from groundnav.model.mission import MavCmd, MissionItem, is_item_index

_Parsed = TypeVar("_Parsed")


def read_and_parse(path: str | os.PathLike[str], parse: Callable[[str, str], _Parsed]) -> _Parsed:
    """Read a mission file (bounded, see `formats.files`) and parse it, naming the file in any error.

    Args:
        path: The file.
        parse: Called with (text, source name), as `parse_plan` and `parse_waypoints` are.

    Returns:
        What `parse` returns.

    Raises:
        FileFormatError: Not a regular file, larger than `MAX_MISSION_BYTES`, not UTF-8
            text, or whatever `parse` raises.
        OSError: The file cannot be read.
    """
    return parse(read_text(path, MAX_MISSION_BYTES), str(path))


def map_jump_targets(
    items: Iterable[MissionItem], to_target: Callable[[float], float]
) -> tuple[MissionItem, ...]:
    """The items with each DO_JUMP target (param1) passed through `to_target`.

    Only targets that hold a plausible index are mapped (see `is_item_index`); a NaN or
    huge param1 is kept as it is, for validation to report.

    Args:
        items: The items, in order.
        to_target: Maps a stored target to the new one, e.g. `lambda row: row - 1`.

    Returns:
        The items; those that are not DO_JUMPs are unchanged.
    """
    return tuple(
        replace(item, param1=float(to_target(item.param1)))
        if item.command == MavCmd.DO_JUMP and is_item_index(item.param1)
        else item
        for item in items
    )


def format_number(value: float) -> str:
    """Shortest decimal text that reads back to the same float ("10", "47.3977419", "nan").

    Args:
        value: The number.

    Returns:
        Its text.
    """
    if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return repr(float(value))
