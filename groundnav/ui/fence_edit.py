"""Keyboard geofence and rally editing as pure operations on `GeoFence` / `RallyPoints`.

The plan screen's fence table lists one row per polygon vertex, fence circle and
rally point, each named by a short reference the `:` commands take too: ``P2.3``
is vertex 3 of polygon 2, ``P2`` the whole polygon, ``C1`` circle 1, ``R4`` rally
point 4 (all 1-based, as shown). Every operation returns new frozen values; the
`MissionEditor` applies them so undo covers fence edits like waypoint edits.
Values that parse but are unflyable (a polygon left with two vertices, a radius
of 0) are kept and reported by the mission's problems, as for waypoints.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

from groundnav.model.geodesy import geodetic_to_local_ne, local_ne_to_geodetic
from groundnav.model.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint, RallyPoints

#: How far a nudge key moves a vertex, a circle's centre or a rally point, m.
NUDGE_M = 1.0
#: A new rally point's offset (north) from the one it follows, m.
NEW_RALLY_STEP_M = 10.0

_REF = re.compile(r"^(?:(P)(\d+)(?:\.(\d+))?|(C)(\d+)|(R)(\d+))$", re.IGNORECASE)


class FenceEditError(ValueError):
    """An edit that names nothing, or a value that is not one; the message says which."""


@dataclass(frozen=True)
class FenceRef:
    """One row of the fence table (0-based indices; `text` is the 1-based name users see).

    Attributes:
        kind: "polygon", "circle" or "rally".
        zone: polygon, circle or rally point index.
        vertex: the vertex of a polygon (-1: the whole polygon, or not a polygon).
    """

    kind: str
    zone: int
    vertex: int = -1

    @property
    def text(self) -> str:
        """``P2.3``, ``P2``, ``C1``, ``R4``."""
        if self.kind == "polygon":
            return f"P{self.zone + 1}" + (f".{self.vertex + 1}" if self.vertex >= 0 else "")
        return f"{'C' if self.kind == 'circle' else 'R'}{self.zone + 1}"


def parse_ref(text: str) -> FenceRef:
    """A reference as typed (``P1.2``, ``P1``, ``C1``, ``R3``; case-insensitive).

    Raises:
        FenceEditError: not of that form, or a 0 index.
    """
    match = _REF.match(text.strip())
    numbers = [int(g) for g in (match.groups() if match else ()) if g and g.isdigit()]
    if match is None or any(n < 1 for n in numbers):
        raise FenceEditError(f"{text!r} is not a fence row: use P<polygon>.<vertex>, P<polygon>, C<circle> or R<rally>, from 1")
    if match.group(1):
        vertex = int(match.group(3)) - 1 if match.group(3) else -1
        return FenceRef("polygon", int(match.group(2)) - 1, vertex)
    if match.group(4):
        return FenceRef("circle", int(match.group(5)) - 1)
    return FenceRef("rally", int(match.group(7)) - 1)


@dataclass(frozen=True)
class FenceRow:
    """What the fence table shows for one reference.

    Attributes:
        ref: the row.
        inclusion: keep-in zone (rally points: True).
        lat_deg, lon_deg: the vertex, centre or point.
        size: a circle's radius, m; a rally point's altitude above home, m; NaN for a vertex.
    """

    ref: FenceRef
    inclusion: bool
    lat_deg: float
    lon_deg: float
    size: float = math.nan


def rows(fence: GeoFence | None, rally: RallyPoints | None) -> list[FenceRow]:
    """Every row: polygon vertices in order, then circles, then rally points."""
    out = []
    for z, polygon in enumerate(fence.polygons if fence else ()):
        out += [FenceRow(FenceRef("polygon", z, k), polygon.inclusion, lat, lon) for k, (lat, lon) in enumerate(polygon.vertices)]
    for z, c in enumerate(fence.circles if fence else ()):
        out.append(FenceRow(FenceRef("circle", z), c.inclusion, c.lat_deg, c.lon_deg, c.radius_m))
    for z, p in enumerate(rally.points if rally else ()):
        out.append(FenceRow(FenceRef("rally", z), True, p.lat_deg, p.lon_deg, p.alt_m))
    return out


def _check(ref: FenceRef, fence: GeoFence, rally: RallyPoints) -> None:
    """Raise unless ``ref`` names something that exists."""
    if ref.kind == "polygon":
        ok = ref.zone < len(fence.polygons) and ref.vertex < len(fence.polygons[ref.zone].vertices)
    elif ref.kind == "circle":
        ok = ref.zone < len(fence.circles)
    else:
        ok = ref.zone < len(rally.points)
    if not ok:
        raise FenceEditError(f"the plan has no {ref.text}")


def _vertex_ref(ref: FenceRef) -> None:
    if ref.kind == "polygon" and ref.vertex < 0:
        raise FenceEditError(f"{ref.text} is a whole polygon: name a vertex ({ref.text}.1, ...)")


def _set_polygon(fence: GeoFence, z: int, polygon: FencePolygon) -> GeoFence:
    return replace(fence, polygons=(*fence.polygons[:z], polygon, *fence.polygons[z + 1 :]))


def _set_circle(fence: GeoFence, z: int, circle: FenceCircle) -> GeoFence:
    return replace(fence, circles=(*fence.circles[:z], circle, *fence.circles[z + 1 :]))


def _set_rally(rally: RallyPoints, z: int, point: RallyPoint) -> RallyPoints:
    return replace(rally, points=(*rally.points[:z], point, *rally.points[z + 1 :]))


def move_to(fence: GeoFence, rally: RallyPoints, ref: FenceRef, lat_deg: float, lon_deg: float) -> tuple[GeoFence, RallyPoints]:
    """Put a vertex, a circle's centre or a rally point at (lat, lon)."""
    _check(ref, fence, rally)
    _vertex_ref(ref)
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
        raise FenceEditError(f"{ref.text}: latitude and longitude must be finite")
    if ref.kind == "polygon":
        polygon = fence.polygons[ref.zone]
        vertices = list(polygon.vertices)
        vertices[ref.vertex] = (lat_deg, lon_deg)
        return _set_polygon(fence, ref.zone, replace(polygon, vertices=tuple(vertices))), rally
    if ref.kind == "circle":
        circle = fence.circles[ref.zone]
        return _set_circle(fence, ref.zone, replace(circle, lat_deg=lat_deg, lon_deg=lon_deg)), rally
    point = rally.points[ref.zone]
    return fence, _set_rally(rally, ref.zone, replace(point, lat_deg=lat_deg, lon_deg=lon_deg))


def position(fence: GeoFence, rally: RallyPoints, ref: FenceRef) -> tuple[float, float]:
    """(lat, lon) of a vertex, a circle's centre or a rally point."""
    _check(ref, fence, rally)
    _vertex_ref(ref)
    if ref.kind == "polygon":
        return fence.polygons[ref.zone].vertices[ref.vertex]
    if ref.kind == "circle":
        return fence.circles[ref.zone].lat_deg, fence.circles[ref.zone].lon_deg
    return rally.points[ref.zone].lat_deg, rally.points[ref.zone].lon_deg


def nudge(fence: GeoFence, rally: RallyPoints, ref: FenceRef, north_m: float, east_m: float) -> tuple[GeoFence, RallyPoints]:
    """Move a vertex, a circle's centre or a rally point by metres north/east."""
    lat, lon = position(fence, rally, ref)
    return move_to(fence, rally, ref, *local_ne_to_geodetic(north_m, east_m, lat, lon))


def insert_after(fence: GeoFence, rally: RallyPoints, ref: FenceRef) -> tuple[tuple[GeoFence, RallyPoints], FenceRef]:
    """A new vertex after a polygon's vertex (halfway to the next), or a rally point after one.

    Returns the new values and the new row.
    """
    _check(ref, fence, rally)
    if ref.kind == "circle":
        raise FenceEditError(f"{ref.text} is a circle: it has no vertices (fence circle RADIUS_M adds another)")
    if ref.kind == "rally":
        p = rally.points[ref.zone]
        lat, lon = local_ne_to_geodetic(NEW_RALLY_STEP_M, 0.0, p.lat_deg, p.lon_deg)
        points = (*rally.points[: ref.zone + 1], RallyPoint(lat, lon, p.alt_m), *rally.points[ref.zone + 1 :])
        return (fence, replace(rally, points=points)), FenceRef("rally", ref.zone + 1)
    _vertex_ref(ref)
    polygon = fence.polygons[ref.zone]
    here = polygon.vertices[ref.vertex]
    there = polygon.vertices[(ref.vertex + 1) % len(polygon.vertices)]
    n, e = geodetic_to_local_ne(there[0], there[1], *here)
    if math.hypot(n, e) < NUDGE_M:  # a one-vertex polygon, or two vertices on top of each other
        n, e = 0.0, 2 * NUDGE_M
    new = local_ne_to_geodetic(n / 2, e / 2, *here)
    vertices = (*polygon.vertices[: ref.vertex + 1], new, *polygon.vertices[ref.vertex + 1 :])
    fence = _set_polygon(fence, ref.zone, replace(polygon, vertices=vertices))
    return (fence, rally), FenceRef("polygon", ref.zone, ref.vertex + 1)


def delete(fence: GeoFence, rally: RallyPoints, ref: FenceRef) -> tuple[GeoFence, RallyPoints]:
    """Delete a vertex (a polygon left with none goes too), a whole polygon, a circle or a rally point."""
    _check(ref, fence, rally)
    if ref.kind == "rally":
        return fence, replace(rally, points=(*rally.points[: ref.zone], *rally.points[ref.zone + 1 :]))
    if ref.kind == "circle":
        return replace(fence, circles=(*fence.circles[: ref.zone], *fence.circles[ref.zone + 1 :])), rally
    polygon = fence.polygons[ref.zone]
    vertices = polygon.vertices[: ref.vertex] + polygon.vertices[ref.vertex + 1 :] if ref.vertex >= 0 else ()
    if vertices:
        return _set_polygon(fence, ref.zone, replace(polygon, vertices=vertices)), rally
    return replace(fence, polygons=(*fence.polygons[: ref.zone], *fence.polygons[ref.zone + 1 :])), rally


def set_inclusion(fence: GeoFence, rally: RallyPoints, ref: FenceRef, inclusion: bool | None) -> tuple[GeoFence, RallyPoints]:
    """Make a polygon (any of its vertices names it) or a circle keep-in (True), keep-out (False),
    or the other one (None)."""
    _check(ref, fence, rally)
    if ref.kind == "rally":
        raise FenceEditError(f"{ref.text} is a rally point: only fence zones are inclusion or exclusion")
    if ref.kind == "polygon":
        polygon = fence.polygons[ref.zone]
        flag = not polygon.inclusion if inclusion is None else inclusion
        return _set_polygon(fence, ref.zone, replace(polygon, inclusion=flag)), rally
    circle = fence.circles[ref.zone]
    flag = not circle.inclusion if inclusion is None else inclusion
    return _set_circle(fence, ref.zone, replace(circle, inclusion=flag)), rally


def set_size(fence: GeoFence, rally: RallyPoints, ref: FenceRef, value: float) -> tuple[GeoFence, RallyPoints]:
    """A circle's radius (m) or a rally point's altitude above home (m)."""
    _check(ref, fence, rally)
    if not math.isfinite(value):
        raise FenceEditError(f"{ref.text}: the value must be finite")
    if ref.kind == "circle":
        return _set_circle(fence, ref.zone, replace(fence.circles[ref.zone], radius_m=value)), rally
    if ref.kind == "rally":
        return fence, _set_rally(rally, ref.zone, replace(rally.points[ref.zone], alt_m=value))
    raise FenceEditError(f"{ref.text} is a polygon: only circles have a radius and rally points an altitude")
