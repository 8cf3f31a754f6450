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
from collections.abc import Callable, Sequence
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
from groundnav.model.geodesy import geodetic_to_local_ne_many, local_ne_to_geodetic
from groundnav.model.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint, RallyPoints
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
    Column("param2", "p2", _parse_float, _fmt(".1f")),
    Column("param1", "p1", _parse_float, _fmt(".1f")),
    Column("param4", "p4", _parse_float, _fmt(".0f")),
)
COLUMN_BY_FIELD = {c.field: c for c in COLUMNS}
PARAM_FIELDS = ("param1", "param2", "param4")


@dataclass(frozen=True)
class ParamMeaning:
    """What a command's param means, as QGC's mission command metadata labels it.

    Attributes:
        label: short name for the column header ("accept", "speed").
        unit: unit shown after the value ("m", "m/s", "" for counts and codes).
    """

    label: str
    unit: str = ""


#: The params each command uses (those the table shows: p1, p2, p4); a param not listed is
#: unused by that command and its cell stays blank. Commands not listed show every param.
PARAM_MEANINGS: dict[int, dict[str, ParamMeaning]] = {
    MavCmd.NAV_WAYPOINT: {"param1": ParamMeaning("hold", "s"), "param2": ParamMeaning("accept", "m"), "param4": ParamMeaning("yaw", "deg")},
    MavCmd.NAV_LOITER_UNLIM: {"param4": ParamMeaning("yaw", "deg")},
    MavCmd.NAV_LOITER_TURNS: {"param1": ParamMeaning("turns")},
    MavCmd.NAV_LOITER_TIME: {"param1": ParamMeaning("time", "s")},
    MavCmd.NAV_RETURN_TO_LAUNCH: {},
    MavCmd.NAV_LAND: {"param1": ParamMeaning("abort alt", "m"), "param4": ParamMeaning("yaw", "deg")},
    MavCmd.NAV_TAKEOFF: {"param1": ParamMeaning("pitch", "deg"), "param4": ParamMeaning("yaw", "deg")},
    MavCmd.NAV_LOITER_TO_ALT: {"param1": ParamMeaning("heading req")},
    MavCmd.NAV_SPLINE_WAYPOINT: {"param1": ParamMeaning("hold", "s")},
    MavCmd.NAV_DELAY: {"param1": ParamMeaning("delay", "s")},
    MavCmd.DO_JUMP: {"param1": ParamMeaning("to item"), "param2": ParamMeaning("repeat")},
    MavCmd.DO_CHANGE_SPEED: {"param1": ParamMeaning("speed type"), "param2": ParamMeaning("speed", "m/s")},
    MavCmd.DO_SET_HOME: {"param1": ParamMeaning("use current")},
}


def param_meaning(command: int, field: str) -> ParamMeaning | None:
    """What `field` (param1/2/4) means for `command`; None when the command does not use it.

    A command without metadata uses every param, under its slot name ("p2").
    """
    meanings = PARAM_MEANINGS.get(command)
    if meanings is None:
        return ParamMeaning(COLUMN_BY_FIELD[field].label)
    return meanings.get(field)


def column_label(command: int | None, field: str) -> str:
    """A column header for the item under the cursor: "accept m" for a waypoint's param2, the
    slot name ("p2") where its command does not use the param."""
    column = COLUMN_BY_FIELD[field]
    meaning = param_meaning(command, field) if field in PARAM_FIELDS and command is not None else None
    if meaning is None:
        return column.label
    return f"{meaning.label} {meaning.unit}".rstrip()


def cell_text(item: MissionItem, field: str) -> str:
    """The table cell of one field: blank where the command does not use it (and it holds no value)."""
    value = getattr(item, field)
    unset = value == 0.0 or (isinstance(value, float) and math.isnan(value))
    if field in PARAM_FIELDS:
        if param_meaning(item.command, field) is None and unset:
            return ""
        if isinstance(value, float) and math.isnan(value):
            return ""  # NaN: "unset, use the vehicle's default"
    elif field in ("lat_deg", "lon_deg") and not is_positional(item) and unset:
        return ""
    elif field == "alt_m" and not has_altitude(item) and unset:
        return ""
    return COLUMN_BY_FIELD[field].fmt(value)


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
        distance_m: Horizontal path from planned home through every positional item, m
            (NaN when `bad_item` is set).
        time_s: Estimated flight time at the plan's hover speed (DO_CHANGE_SPEED applied) plus holds, s.
        speeds_mps: The lowest and highest speed the legs were timed at, m/s (NaN when no leg
            has a length).
        bad_item: The first item whose position is not on Earth (lat outside -90..90, lon
            outside -180..180), which makes distances meaningless; None when every position is.
    """

    distance_m: float
    time_s: float
    speeds_mps: tuple[float, float] = (math.nan, math.nan)
    bad_item: int | None = None


class MissionEditor:
    """A mission under edit with an undo stack.

    Args:
        mission: The initial mission (an empty one when None).
    """

    def __init__(self, mission: Mission | None = None, source: object = None) -> None:
        self.mission = mission or Mission()
        #: Where the mission came from (the planner keeps its file path here): undo restores
        #: it with the mission, so undoing a file open never shows old items under the new name.
        self.source = source
        self._undo: list[tuple[Mission, object]] = []

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The items, in upload order."""
        return self.mission.items

    @property
    def can_undo(self) -> bool:
        """True when there is an edit to undo."""
        return bool(self._undo)

    def _push(self) -> None:
        self._undo.append((self.mission, self.source))
        del self._undo[:-UNDO_LIMIT]

    def _set_items(self, items: tuple[MissionItem, ...] | list[MissionItem]) -> None:
        self._push()
        self.mission = replace(self.mission, items=tuple(items))

    def load(self, mission: Mission, source: object = None) -> None:
        """Replace the whole mission and its source (a file open or a download); undoable."""
        self._push()
        self.mission, self.source = mission, source

    def rename(self, source: object) -> None:
        """The mission was saved as `source`: it and the edits made since it was loaded now belong there."""
        for i in range(len(self._undo) - 1, -1, -1):
            mission, old = self._undo[i]
            if old != self.source:
                break
            self._undo[i] = (mission, source)
        self.source = source

    def undo(self) -> bool:
        """Revert the last edit (a load reverts to the previous mission and source); False when there was none."""
        if not self._undo:
            return False
        self.mission, self.source = self._undo.pop()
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
        self._push()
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
        for index, item in enumerate(self.items):
            if item.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0:
                speed_mps = item.param2
            if item.command == MavCmd.NAV_LOITER_TIME or item.command == MavCmd.NAV_WAYPOINT:
                if math.isfinite(item.param1) and item.param1 > 0:
                    time_s += item.param1
            if not is_positional(item):
                continue
            if not _on_earth(item):
                return MissionStats(math.nan, math.nan, bad_item=index)
            points.append((item.lat_deg, item.lon_deg))
            speeds.append(speed_mps)
        used = (math.nan, math.nan)
        if len(points) >= 2:
            lat, lon = np.array(points).T
            ne = geodetic_to_local_ne_many(lat, lon, lat[0], lon[0])
            legs_m = np.hypot(*np.diff(ne, axis=0).T)
            distance_m = float(legs_m.sum())
            leg_speeds = np.maximum(np.array(speeds[-len(legs_m) :]), 0.1)
            time_s += float((legs_m / leg_speeds).sum())
            flown = leg_speeds[legs_m > 0.0]
            if flown.size:
                used = (float(flown.min()), float(flown.max()))
        return MissionStats(distance_m, time_s, used)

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
        positional = [it for it in self.items if is_positional(it) and _on_earth(it)]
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


    def edit_fence_rally(self, fence: GeoFence | None, rally: RallyPoints | None) -> None:
        """Replace the plan's geofence and rally points (None: none); undoable."""
        self._push()
        self.mission = replace(self.mission, fence=fence, rally=rally)

    def edit_fence(self, edit: Callable[[GeoFence, RallyPoints], tuple[GeoFence, RallyPoints]]) -> None:
        """Apply one `groundnav.ui.fence_edit` operation to the plan's fence and rally points; undoable.

        ``edit`` may raise (`FenceEditError`): the plan is then unchanged. A fence or rally
        list left with nothing in it becomes None, as a plan that never had one.
        """
        fence, rally = edit(self.mission.fence or GeoFence(), self.mission.rally or RallyPoints())
        self.edit_fence_rally(None if fence.empty else fence, None if rally.empty else rally)

    def add_fence_zone(self, kind: str, lat_deg: float, lon_deg: float, size_m: float, inclusion: bool) -> None:
        """Add a fence circle (``size_m`` = radius) or a square polygon (``size_m`` = side) centred here."""
        if not (math.isfinite(size_m) and size_m > 0):
            raise ValueError(f"the {kind} size must be > 0 m, got {size_m:g}")
        fence = self.mission.fence or GeoFence()
        if kind == "circle":
            fence = replace(fence, circles=(*fence.circles, FenceCircle(inclusion, lat_deg, lon_deg, size_m)))
        else:
            h = size_m / 2
            corners = tuple(local_ne_to_geodetic(n, e, lat_deg, lon_deg) for n, e in ((h, -h), (h, h), (-h, h), (-h, -h)))
            fence = replace(fence, polygons=(*fence.polygons, FencePolygon(inclusion, corners)))
        self.edit_fence_rally(fence, self.mission.rally)

    def add_rally(self, lat_deg: float, lon_deg: float, alt_rel_m: float) -> None:
        """Add a rally point (altitude above home)."""
        rally = self.mission.rally or RallyPoints()
        self.edit_fence_rally(self.mission.fence, replace(rally, points=(*rally.points, RallyPoint(lat_deg, lon_deg, alt_rel_m))))

    def local_fence_rally(self, ref_deg: tuple[float, float] | None = None) -> dict[str, tuple]:
        """The plan's geofence and rally points in north/east metres, as `MapView` fields.

        Args:
            ref_deg: (lat, lon) of the origin; the planned home (else the first item) when None.
        """
        if ref_deg is None:
            ref = self.mission.planned_home or next((it for it in self.items if is_positional(it)), None)
            ref_deg = None if ref is None else (ref.lat_deg, ref.lon_deg)
        fence, rally = self.mission.fence, self.mission.rally
        if ref_deg is None or (fence is None and rally is None):
            return {}

        def ne(points: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
            got = geodetic_to_local_ne_many([p[0] for p in points], [p[1] for p in points], *ref_deg)
            return tuple((float(n), float(e)) for n, e in got)

        polygons = tuple((p.inclusion, ne(p.vertices)) for p in fence.polygons if p.vertices) if fence else ()
        circles = tuple(
            (c.inclusion, *ne([(c.lat_deg, c.lon_deg)])[0], c.radius_m) for c in fence.circles
        ) if fence else ()  # fmt: skip
        points = ne([(p.lat_deg, p.lon_deg) for p in rally.points]) if rally and rally.points else ()
        return {"fence_polygons_ne_m": polygons, "fence_circles_ne_m": circles, "rally_ne_m": points}


def _on_earth(item: MissionItem) -> bool:
    """True when an item's latitude and longitude are a place (find_problems reports the others)."""
    return -90.0 <= item.lat_deg <= 90.0 and -180.0 <= item.lon_deg <= 180.0


def _acceptance_radius_m(item: MissionItem) -> float:
    """The circle to draw: param2 of a waypoint, the default when 0 ("vehicle's NAV_ACC_RAD")."""
    if item.command != MavCmd.NAV_WAYPOINT:
        return 0.0
    return item.param2 if item.param2 > 0 else DEFAULT_ACCEPTANCE_RADIUS_M
