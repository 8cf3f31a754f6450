"""Keyboard mission editing as pure operations on a `Mission`, with undo.

The plan screen's table is a view of a `MissionEditor`: every key maps to one method
here, each method replaces the (frozen) mission and pushes the old one on the undo
stack. Cell text is parsed per column; text that is not a value raises `CellError`
naming the row and field, while values that parse but are out of range are kept and
reported by `problems()` (`groundnav.model.mission.find_problems`), so the offending
cell can be marked until it is fixed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from groundnav.model.mission import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    GLOBAL_FRAMES,
    NAV_POSITION_COMMANDS,
    MavCmd,
    Mission,
    MissionItem,
    MissionValidationError,
    find_problems,
    waypoint,
)
from groundnav.model.geodesy import geodetic_to_local_ne  # noqa: F401  (ui/live.py's map imports it from here)
from groundnav.model.geodesy import geodetic_to_local_ne_many, local_ne_to_geodetic
#: Distance between a new waypoint and the one it follows, m (north).
NEW_WAYPOINT_STEP_M = 10.0
#: Altitude of the first waypoint of an empty plan, m above home.
DEFAULT_ALT_REL_M = 10.0
#: Undo depth.
UNDO_LIMIT = 200

#: Short names for the commands the planner shows by name.
COMMAND_NAMES: dict[int, str] = {
    MavCmd.NAV_WAYPOINT: "WAYPOINT",
    MavCmd.NAV_LOITER_UNLIM: "LOITER_UNLIM",
    MavCmd.NAV_LOITER_TURNS: "LOITER_TURNS",
    MavCmd.NAV_LOITER_TIME: "LOITER_TIME",
    MavCmd.NAV_RETURN_TO_LAUNCH: "RTL",
    MavCmd.NAV_LAND: "LAND",
    MavCmd.NAV_TAKEOFF: "TAKEOFF",
    MavCmd.NAV_LOITER_TO_ALT: "LOITER_TO_ALT",
    MavCmd.NAV_SPLINE_WAYPOINT: "SPLINE_WP",
    MavCmd.NAV_DELAY: "DELAY",
    MavCmd.DO_JUMP: "DO_JUMP",
    MavCmd.DO_CHANGE_SPEED: "CHANGE_SPEED",
    MavCmd.DO_SET_HOME: "SET_HOME",
}
_COMMANDS_BY_NAME = {name: num for num, name in COMMAND_NAMES.items()}


class CellError(ValueError):
    """Cell text that is not a value for its column.

    Attributes:
        row: Item index.
        field: `MissionItem` attribute of the column.
        reason: What is wrong.
    """

    def __init__(self, row: int, field: str, reason: str) -> None:
        self.row = row
        self.field = field
        self.reason = reason
        super().__init__(f"item {row}, {field}: {reason}")


def command_name(command: int) -> str:
    """Name of a MAV_CMD for the table (its number when unnamed)."""
    return COMMAND_NAMES.get(command, str(command))


def _parse_float(text: str) -> float:
    try:
        value = float(text)  # "nan" is MAVLink's "unset" and allowed
    except ValueError:
        raise ValueError("not a number") from None
    if math.isinf(value):
        raise ValueError("must be finite")
    return value


def _parse_command(text: str) -> int:
    word = text.strip().upper()
    if word in _COMMANDS_BY_NAME:
        return _COMMANDS_BY_NAME[word]
    try:
        value = int(word)
    except ValueError:
        raise ValueError(f"not a command name ({', '.join(_COMMANDS_BY_NAME)}) or MAV_CMD number") from None
    if not 0 <= value <= 65535:
        raise ValueError("MAV_CMD must be in 0..65535")
    return value


@dataclass(frozen=True)
class Column:
    """One editable table column.

    Attributes:
        field: `MissionItem` attribute.
        label: Header text (with unit).
        parse: Text -> value; raises ValueError with the reason on bad text.
        fmt: Value -> cell text.
    """

    field: str
    label: str
    parse: Callable[[str], float | int]
    fmt: Callable[[float], str]


def _fmt(spec: str) -> Callable[[float], str]:
    return lambda v: "nan" if isinstance(v, float) and math.isnan(v) else format(v, spec)


COLUMNS: tuple[Column, ...] = (
    Column("command", "command", _parse_command, command_name),
    Column("lat_deg", "lat deg", _parse_float, _fmt(".7f")),
    Column("lon_deg", "lon deg", _parse_float, _fmt(".7f")),
    Column("alt_m", "alt m", _parse_float, _fmt(".1f")),
    Column("param2", "accept m (p2)", _parse_float, _fmt(".1f")),
    Column("param1", "hold s (p1)", _parse_float, _fmt(".1f")),
    Column("param4", "yaw deg (p4)", _parse_float, _fmt(".0f")),
)
COLUMN_BY_FIELD = {c.field: c for c in COLUMNS}


def has_altitude(item: MissionItem) -> bool:
    """True when an item is a navigation command with a global-frame altitude."""
    return item.frame in GLOBAL_FRAMES and item.command in NAV_POSITION_COMMANDS


def is_positional(item: MissionItem) -> bool:
    """True when an item has a global position to show and fly to (0, 0 means "here" for takeoff/land)."""
    return has_altitude(item) and not (item.lat_deg == 0.0 and item.lon_deg == 0.0)


@dataclass(frozen=True)
class MissionStats:
    """Planned path length and time.

    Attributes:
        distance_m: Horizontal path from planned home through every positional item, m.
        time_s: Estimated flight time at the plan's hover speed (DO_CHANGE_SPEED applied) plus holds, s.
    """

    distance_m: float
    time_s: float


class MissionEditor:
    """A mission under edit with an undo stack.

    Args:
        mission: The initial mission (an empty one when None).
    """

    def __init__(self, mission: Mission | None = None) -> None:
        self.mission = mission or Mission()
        self._undo: list[Mission] = []

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The items, in upload order."""
        return self.mission.items

    @property
    def can_undo(self) -> bool:
        """True when there is an edit to undo."""
        return bool(self._undo)

    def _set_items(self, items: tuple[MissionItem, ...] | list[MissionItem]) -> None:
        self._undo.append(self.mission)
        del self._undo[:-UNDO_LIMIT]
        self.mission = replace(self.mission, items=tuple(items))

    def load(self, mission: Mission) -> None:
        """Replace the whole mission (a file open or a download); undoable."""
        self._undo.append(self.mission)
        self.mission = mission

    def undo(self) -> bool:
        """Revert the last edit; returns False when there was none."""
        if not self._undo:
            return False
        self.mission = self._undo.pop()
        return True

    def _new_waypoint_after(self, index: int) -> MissionItem:
        before = [it for it in self.items[: index + 1] if is_positional(it)]
        if before:
            prev = before[-1]
            lat, lon = local_ne_to_geodetic(NEW_WAYPOINT_STEP_M, 0.0, prev.lat_deg, prev.lon_deg)
            alt = prev.alt_m
            radius = prev.param2 if prev.command == MavCmd.NAV_WAYPOINT and prev.param2 > 0 else DEFAULT_ACCEPTANCE_RADIUS_M
            return waypoint(lat, lon, alt, acceptance_radius_m=radius)
        home = self.mission.planned_home
        if home is not None:
            lat, lon = local_ne_to_geodetic(NEW_WAYPOINT_STEP_M, 0.0, home.lat_deg, home.lon_deg)
            return waypoint(lat, lon, DEFAULT_ALT_REL_M)
        return waypoint(0.0, 0.0, DEFAULT_ALT_REL_M)

    def add(self) -> int:
        """Append a waypoint after the last item; returns its index."""
        item = self._new_waypoint_after(len(self.items) - 1)
        self._set_items([*self.items, item])
        return len(self.items) - 1

    def insert_after(self, index: int) -> int:
        """Insert a waypoint after `index` (at the start when the plan is empty); returns its index."""
        at = min(max(index + 1, 0), len(self.items))
        item = self._new_waypoint_after(at - 1)
        items = list(self.items)
        items.insert(at, item)
        self._set_items(items)
        return at

    def delete(self, index: int) -> bool:
        """Remove an item; returns False when the index is out of range."""
        if not 0 <= index < len(self.items):
            return False
        items = list(self.items)
        del items[index]
        self._set_items(items)
        return True

    def move(self, index: int, delta: int) -> int:
        """Move an item up (delta < 0) or down; returns its new index."""
        to = min(max(index + delta, 0), len(self.items) - 1)
        if not 0 <= index < len(self.items) or to == index:
            return index
        items = list(self.items)
        items.insert(to, items.pop(index))
        self._set_items(items)
        return to

    def set_cell(self, index: int, field: str, text: str) -> None:
        """Set one field of one item from cell text.

        Raises:
            CellError: The text is not a value for that column (nothing changes).
        """
        column = COLUMN_BY_FIELD[field]
        if not 0 <= index < len(self.items):
            raise CellError(index, field, "no such item")
        try:
            value = column.parse(text)
        except ValueError as exc:
            raise CellError(index, field, f"{text!r} is {exc}") from None
        items = list(self.items)
        items[index] = replace(items[index], **{field: value})
        self._set_items(items)

    def set_altitude(self, first: int, last: int, alt_m: float) -> int:
        """Set the altitude of items first..last (inclusive) that have a position.

        Returns:
            How many items changed.

        Raises:
            CellError: alt_m is not finite.
        """
        if not math.isfinite(alt_m):
            raise CellError(first, "alt_m", f"altitude {alt_m} is not finite")
        lo, hi = max(0, min(first, last)), min(len(self.items) - 1, max(first, last))
        items = list(self.items)
        changed = 0
        for i in range(lo, hi + 1):
            if has_altitude(items[i]):
                items[i] = replace(items[i], alt_m=alt_m)
                changed += 1
        if changed:
            self._set_items(items)
        return changed

    def set_home(self, home: MissionItem | None) -> None:
        """Replace the planned home; undoable."""
        self._undo.append(self.mission)
        self.mission = replace(self.mission, planned_home=home)

    def problems(self) -> list[MissionValidationError]:
        """Every validation problem of the current mission."""
        return find_problems(self.mission)

    def stats(self) -> MissionStats:
        """Path length from home through the positional items, and the estimated time."""
        speed_mps = self.mission.meta.hover_speed_mps
        home = self.mission.planned_home
        points = [(home.lat_deg, home.lon_deg)] if home is not None else []
        speeds = []  # the speed each positional item is flown to at
        distance_m = time_s = 0.0
        for item in self.items:
            if item.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0:
                speed_mps = item.param2
            if item.command == MavCmd.NAV_LOITER_TIME or item.command == MavCmd.NAV_WAYPOINT:
                if math.isfinite(item.param1) and item.param1 > 0:
                    time_s += item.param1
            if is_positional(item):
                points.append((item.lat_deg, item.lon_deg))
                speeds.append(speed_mps)
        if len(points) >= 2:
            lat, lon = np.array(points).T
            ne = geodetic_to_local_ne_many(lat, lon, lat[0], lon[0])
            legs_m = np.hypot(*np.diff(ne, axis=0).T)
            distance_m = float(legs_m.sum())
            leg_speeds = np.maximum(np.array(speeds[-len(legs_m):]), 0.1)
            time_s += float((legs_m / leg_speeds).sum())
        return MissionStats(distance_m, time_s)

    def local_waypoints(
        self, ref_deg: tuple[float, float] | None = None
    ) -> tuple[tuple[tuple[float, float], ...], tuple[float, ...]]:
        """North/east metres of the positional items from a reference point.

        Args:
            ref_deg: (lat, lon) of the origin, deg; the planned home (else the first
                item) when None.

        Returns:
            (positions, acceptance radii in m: a waypoint's param2, the 3 m default when it
            is 0 (the vehicle's NAV_ACC_RAD), 0 for items without one).
        """
        positional = [it for it in self.items if is_positional(it)]
        home = self.mission.planned_home
        if ref_deg is None and home is not None:
            ref_deg = (home.lat_deg, home.lon_deg)
        if ref_deg is None and positional:
            ref_deg = (positional[0].lat_deg, positional[0].lon_deg)
        if ref_deg is None:
            return (), ()
        ne = geodetic_to_local_ne_many([it.lat_deg for it in positional], [it.lon_deg for it in positional], *ref_deg)
        pts = tuple((float(n), float(e)) for n, e in ne)
        radii = tuple(_acceptance_radius_m(it) for it in positional)
        return pts, radii


def _acceptance_radius_m(item: MissionItem) -> float:
    """The circle to draw: param2 of a waypoint, the default when 0 ("vehicle's NAV_ACC_RAD")."""
    if item.command != MavCmd.NAV_WAYPOINT:
        return 0.0
    return item.param2 if item.param2 > 0 else DEFAULT_ACCEPTANCE_RADIUS_M
