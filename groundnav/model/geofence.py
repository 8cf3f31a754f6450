"""Geofence and rally points: the `.plan` `geoFence` / `rallyPoints` sections as domain types.

Shaped as QGC writes them: polygons (`inclusion`, `polygon` of [lat, lon], `version`)
and circles (`inclusion`, `circle: {center, radius}`, `version`) in a fence of
`version` 2; rally points [lat, lon, alt above home] in `version` 2. Keys groundnav
does not know are kept in `extra` and written back, so a QGC file survives a round
trip. On the wire (MAV_MISSION_TYPE_FENCE / RALLY) each polygon vertex is one
NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION item with param1 = the vertex count,
a circle one NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION item with param1 = the radius,
a rally point one NAV_RALLY_POINT item; a NAV_FENCE_RETURN_POINT is QGC's
`breachReturn` [lat, lon, alt] (kept in `GeoFence.extra`). `fence_items` /
`fence_from_items` and `rally_items` / `rally_from_items` convert.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from groundnav.model.mission import MavFrame, Mission, MissionItem, MissionType


class FenceCmd(IntEnum):
    """MAV_CMD numbers of fence and rally items (common.xml)."""

    RETURN_POINT = 5000
    POLYGON_VERTEX_INCLUSION = 5001
    POLYGON_VERTEX_EXCLUSION = 5002
    CIRCLE_INCLUSION = 5003
    CIRCLE_EXCLUSION = 5004
    RALLY_POINT = 5100


#: The `geoFence` key of the breach return point, as QGC writes it for ArduPilot.
BREACH_RETURN = "breachReturn"
#: MAV_SYS_STATUS_GEOFENCE: SYS_STATUS's geofence bit (health cleared while breached, PX4 and ArduPilot).
SYS_STATUS_GEOFENCE = 1 << 20


def fence_breached(present: int, enabled: int, health: int) -> bool:
    """True when SYS_STATUS says the geofence is in force and breached."""
    return bool(present & enabled & SYS_STATUS_GEOFENCE) and not health & SYS_STATUS_GEOFENCE


@dataclass(frozen=True)
class FencePolygon:
    """One fence polygon.

    Attributes:
        inclusion: the vehicle must stay inside (False: must stay out).
        vertices: (lat_deg, lon_deg) corners in order, at least 3.
        version: QGC's polygon format version.
        extra: keys of the `.plan` object groundnav does not know, kept as read.
    """

    inclusion: bool
    vertices: tuple[tuple[float, float], ...]
    version: int = 1
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FenceCircle:
    """One fence circle.

    Attributes:
        inclusion: the vehicle must stay inside (False: must stay out).
        lat_deg, lon_deg: centre.
        radius_m: radius, m.
        version: QGC's circle format version.
        extra: unknown keys of the circle entry, kept.
        circle_extra: unknown keys of its inner `circle` object, kept.
    """

    inclusion: bool
    lat_deg: float
    lon_deg: float
    radius_m: float
    version: int = 1
    extra: Mapping[str, Any] = field(default_factory=dict)
    circle_extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class GeoFence:
    """A plan's geofence: polygons and circles.

    Attributes:
        polygons, circles: the zones.
        version: QGC's `geoFence` format version.
        extra: unknown keys of the `geoFence` object (e.g. ArduPilot's `breachReturn`), kept.
    """

    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    version: int = 2
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        """Nothing to upload and nothing to keep."""
        return not (self.polygons or self.circles or self.extra)


@dataclass(frozen=True)
class RallyPoint:
    """A safe landing point RTL may use instead of home.

    Attributes:
        lat_deg, lon_deg: position.
        alt_m: altitude above home, m.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True)
class RallyPoints:
    """A plan's rally points.

    Attributes:
        points: in upload order.
        version: QGC's `rallyPoints` format version.
        extra: unknown keys, kept.
    """

    points: tuple[RallyPoint, ...] = ()
    version: int = 2
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        """Nothing to upload and nothing to keep."""
        return not (self.points or self.extra)


def fence_problems(fence: GeoFence) -> list[str]:
    """What makes a fence unflyable (empty when none): too few vertices, bad radius or position."""
    problems = []
    for i, polygon in enumerate(fence.polygons):
        if len(polygon.vertices) < 3:
            problems.append(f"fence polygon {i + 1}: {len(polygon.vertices)} vertices, needs at least 3")
        problems += [
            f"fence polygon {i + 1} vertex {k + 1}: {why}" for k, v in enumerate(polygon.vertices) if (why := _where(*v))
        ]
    for i, circle in enumerate(fence.circles):
        if not (math.isfinite(circle.radius_m) and circle.radius_m > 0):
            problems.append(f"fence circle {i + 1}: radius {circle.radius_m} m, must be > 0")
        if why := _where(circle.lat_deg, circle.lon_deg):
            problems.append(f"fence circle {i + 1}: {why}")
    return problems


def rally_problems(rally: RallyPoints) -> list[str]:
    """What makes rally points unusable (empty when none)."""
    problems = [f"rally point {i + 1}: {why}" for i, p in enumerate(rally.points) if (why := _where(p.lat_deg, p.lon_deg))]
    return problems + [
        f"rally point {i + 1}: altitude {p.alt_m} m" for i, p in enumerate(rally.points) if not math.isfinite(p.alt_m)
    ]


def _where(lat_deg: float, lon_deg: float) -> str:
    if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
        return f"latitude {lat_deg} outside [-90, 90]"
    if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
        return f"longitude {lon_deg} outside [-180, 180]"
    return ""


def fence_items(fence: GeoFence) -> tuple[MissionItem, ...]:
    """The MAV_MISSION_TYPE_FENCE items: a breach return point, polygons, then circles (QGC's order)."""
    items: list[MissionItem] = []
    back = fence.extra.get(BREACH_RETURN)
    if isinstance(back, list) and len(back) == 3 and all(isinstance(v, (int, float)) for v in back):
        items.append(MissionItem(FenceCmd.RETURN_POINT, MavFrame.GLOBAL, 0.0, 0.0, 0.0, 0.0, *map(float, back)))
    for polygon in fence.polygons:
        cmd = FenceCmd.POLYGON_VERTEX_INCLUSION if polygon.inclusion else FenceCmd.POLYGON_VERTEX_EXCLUSION
        items += [
            MissionItem(cmd, MavFrame.GLOBAL, float(len(polygon.vertices)), 0.0, 0.0, 0.0, lat, lon, 0.0)
            for lat, lon in polygon.vertices
        ]
    for c in fence.circles:
        cmd = FenceCmd.CIRCLE_INCLUSION if c.inclusion else FenceCmd.CIRCLE_EXCLUSION
        items.append(MissionItem(cmd, MavFrame.GLOBAL, c.radius_m, 0.0, 0.0, 0.0, c.lat_deg, c.lon_deg, 0.0))
    return tuple(items)


def fence_from_items(items: Sequence[MissionItem]) -> GeoFence:
    """The fence a vehicle returned (the inverse of `fence_items`).

    Raises:
        ValueError: an item that is not a fence item, or a polygon whose vertex count
            does not match its items (names the item).
    """
    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    extra: dict[str, Any] = {}
    i = 0
    while i < len(items):
        item = items[i]
        if item.command == FenceCmd.RETURN_POINT:
            extra[BREACH_RETURN] = [item.lat_deg, item.lon_deg, item.alt_m]
            i += 1
            continue
        if item.command in (FenceCmd.CIRCLE_INCLUSION, FenceCmd.CIRCLE_EXCLUSION):
            circles.append(FenceCircle(item.command == FenceCmd.CIRCLE_INCLUSION, item.lat_deg, item.lon_deg, item.param1))
            i += 1
            continue
        if item.command not in (FenceCmd.POLYGON_VERTEX_INCLUSION, FenceCmd.POLYGON_VERTEX_EXCLUSION):
            raise ValueError(f"fence item {i}: command {item.command} is not a fence item")
        count = item.param1
        if not (math.isfinite(count) and count == int(count) and 3 <= count <= len(items) - i):
            raise ValueError(f"fence item {i}: polygon of {count} vertices, {len(items) - i} items left")
        run = items[i : i + int(count)]
        if any(v.command != item.command or v.param1 != count for v in run):
            raise ValueError(f"fence item {i}: the polygon's {int(count)} items differ in command or count")
        polygons.append(FencePolygon(item.command == FenceCmd.POLYGON_VERTEX_INCLUSION,
                                     tuple((v.lat_deg, v.lon_deg) for v in run)))  # fmt: skip
        i += int(count)
    return GeoFence(tuple(polygons), tuple(circles), extra=extra)


def rally_items(rally: RallyPoints) -> tuple[MissionItem, ...]:
    """The MAV_MISSION_TYPE_RALLY items: NAV_RALLY_POINT, altitude above home."""
    return tuple(
        MissionItem(FenceCmd.RALLY_POINT, MavFrame.GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, 0.0, p.lat_deg, p.lon_deg, p.alt_m)
        for p in rally.points
    )


def rally_from_items(items: Sequence[MissionItem]) -> RallyPoints:
    """The rally points a vehicle returned.

    Raises:
        ValueError: an item that is not NAV_RALLY_POINT (names it).
    """
    for i, item in enumerate(items):
        if item.command != FenceCmd.RALLY_POINT:
            raise ValueError(f"rally item {i}: command {item.command} is not NAV_RALLY_POINT")
    return RallyPoints(tuple(RallyPoint(item.lat_deg, item.lon_deg, item.alt_m) for item in items))


def transfer_lists(mission: Mission, with_fence_rally: bool = True) -> list[tuple[str, MissionType, tuple[MissionItem, ...]]]:
    """(name, MAV_MISSION_TYPE, items) to upload, mission first.

    With ``with_fence_rally`` (a `.plan`, the planner) the fence and rally lists follow,
    as QGC sends them: a plan without a fence clears the vehicle's.
    """
    lists = [("mission", MissionType.MISSION, mission.items)]
    if with_fence_rally:
        lists.append(("fence", MissionType.FENCE, fence_items(mission.fence or GeoFence())))
        lists.append(("rally", MissionType.RALLY, rally_items(mission.rally or RallyPoints())))
    return lists


def plan_from_lists(items: tuple[MissionItem, ...], fence: Sequence[MissionItem], rally: Sequence[MissionItem]) -> Mission:
    """A plan from the three lists a vehicle returned (empty fence or rally: None).

    Raises:
        ValueError: the fence or rally list is malformed (names the item).
    """
    return Mission(
        items=items,
        fence=fence_from_items(fence) if fence else None,
        rally=rally_from_items(rally) if rally else None,
    )
