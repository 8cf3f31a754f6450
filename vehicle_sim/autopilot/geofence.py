"""Geofence and rally points: their items, validation and the breach test (PX4 semantics).

A fence is a list of MISSION_TYPE_FENCE items: polygons as runs of
NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION items (param1 = the polygon's vertex
count, the same on every vertex of it) and circles as NAV_FENCE_CIRCLE_INCLUSION/
EXCLUSION (param1 = radius, m); a NAV_FENCE_RETURN_POINT (MAVProxy's legacy
fence files) is stored and ignored. As PX4: the vehicle is inside the fence when it is
inside at least one inclusion zone (if there is any) and in no exclusion zone.
Rally points are NAV_RALLY_POINT items (MISSION_TYPE_RALLY): RTL goes to the
nearest one when it is closer than home.

`Geofence.zones_from` turns the items into local north/east zones once (when the
items or the estimator origin change); `Geofence.breach` is then a few numpy
operations per zone, cheap enough for every autopilot tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from vehicle_sim.autopilot.mission import ItemProblem, MissionItem, MissionResult, POSITION_FRAMES

#: Largest fence or rally list the vehicle stores.
MAX_FENCE_ITEMS = 256
MAX_RALLY_ITEMS = 32


class FenceCmd(IntEnum):
    """MAV_CMD numbers of fence and rally items (common.xml)."""

    RETURN_POINT = 5000  # stored and returned, as PX4 does; RTL uses rally points instead
    POLYGON_VERTEX_INCLUSION = 5001
    POLYGON_VERTEX_EXCLUSION = 5002
    CIRCLE_INCLUSION = 5003
    CIRCLE_EXCLUSION = 5004
    RALLY_POINT = 5100


class GfAction(IntEnum):
    """GF_ACTION values (PX4's numbers; 4 is PX4's flight termination, not offered)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RTL = 3
    LAND = 5


_POLYGON = (FenceCmd.POLYGON_VERTEX_INCLUSION, FenceCmd.POLYGON_VERTEX_EXCLUSION)
_CIRCLE = (FenceCmd.CIRCLE_INCLUSION, FenceCmd.CIRCLE_EXCLUSION)
_INCLUSION = (FenceCmd.POLYGON_VERTEX_INCLUSION, FenceCmd.CIRCLE_INCLUSION)


def _position_problem(item: MissionItem, what: str) -> ItemProblem | None:
    def bad(result: MissionResult, reason: str) -> ItemProblem:
        return ItemProblem(item.seq, result, f"{what} item {item.seq}: {reason}")

    if item.frame not in POSITION_FRAMES:
        return bad(MissionResult.UNSUPPORTED_FRAME, f"frame {item.frame} is not a global frame")
    if not -90.0 <= item.lat_deg <= 90.0:
        return bad(MissionResult.INVALID_PARAM5_X, f"latitude {item.lat_deg:.7f} out of range")
    if not -180.0 <= item.lon_deg <= 180.0:
        return bad(MissionResult.INVALID_PARAM6_Y, f"longitude {item.lon_deg:.7f} out of range")
    return None


def _sequence_problem(items: Sequence[MissionItem], limit: int, what: str) -> ItemProblem | None:
    if len(items) > limit:
        return ItemProblem(len(items) - 1, MissionResult.NO_SPACE, f"{what} of {len(items)} items > {limit}")
    for i, item in enumerate(items):
        if item.seq != i:
            return ItemProblem(item.seq, MissionResult.INVALID_SEQUENCE, f"{what} item {i} has seq {item.seq}")
    return None


def check_fence(items: Sequence[MissionItem]) -> ItemProblem | None:
    """Why a fence upload is refused (the first problem), or None when it is valid."""
    problem = _sequence_problem(items, MAX_FENCE_ITEMS, "fence")
    if problem is not None:
        return problem
    i = 0
    while i < len(items):
        item = items[i]
        problem = _position_problem(item, "fence")
        if problem is not None:
            return problem
        if item.command == FenceCmd.RETURN_POINT:
            i += 1
            continue
        if item.command in _CIRCLE:
            if not (math.isfinite(item.param1) and item.param1 > 0.0):
                return ItemProblem(item.seq, MissionResult.INVALID_PARAM1,
                                   f"fence item {item.seq}: circle radius {item.param1} m invalid")  # fmt: skip
            i += 1
            continue
        if item.command not in _POLYGON:
            return ItemProblem(item.seq, MissionResult.UNSUPPORTED,
                               f"fence item {item.seq}: command {item.command} is not a fence item")  # fmt: skip
        count = item.param1
        if not (math.isfinite(count) and count == int(count) and 3 <= count <= len(items) - i):
            return ItemProblem(item.seq, MissionResult.INVALID_PARAM1,
                               f"fence item {item.seq}: polygon of {count} vertices (needs 3 to {len(items) - i})")  # fmt: skip
        for vertex in items[i : i + int(count)]:
            problem = _position_problem(vertex, "fence")
            if problem is not None:
                return problem
            if vertex.command != item.command or vertex.param1 != count:
                return ItemProblem(vertex.seq, MissionResult.INVALID_PARAM1,
                                   f"fence item {vertex.seq}: polygon from item {item.seq} has {int(count)} vertices")  # fmt: skip
        i += int(count)
    return None


def check_rally(items: Sequence[MissionItem]) -> ItemProblem | None:
    """Why a rally upload is refused (the first problem), or None when it is valid."""
    problem = _sequence_problem(items, MAX_RALLY_ITEMS, "rally")
    if problem is not None:
        return problem
    for item in items:
        if item.command != FenceCmd.RALLY_POINT:
            return ItemProblem(item.seq, MissionResult.UNSUPPORTED,
                               f"rally item {item.seq}: command {item.command} is not NAV_RALLY_POINT")  # fmt: skip
        problem = _position_problem(item, "rally")
        if problem is not None:
            return problem
        if not math.isfinite(item.z):
            return ItemProblem(item.seq, MissionResult.INVALID_PARAM7, f"rally item {item.seq}: altitude {item.z}")
    return None


@dataclass(frozen=True, slots=True)
class Zone:
    """One fence zone in local north/east metres about the estimator origin.

    A polygon keeps its edges ready for the ray-casting test (from-vertex
    ``n1, e1``, to-vertex ``n2``, and ``de/dn`` of each edge), so a check is a
    few vectorised comparisons.

    Attributes:
        inclusion: the vehicle must be inside (else: must stay out).
        radius_m: a circle's radius about (``n1[0]``, ``e1[0]``); NaN for a polygon.
    """

    inclusion: bool
    radius_m: float
    n1: np.ndarray
    e1: np.ndarray
    n2: np.ndarray
    slope: np.ndarray

    @classmethod
    def polygon(cls, inclusion: bool, ne_m: np.ndarray) -> Zone:
        """A polygon zone from its (k, 2) vertices."""
        n1, e1 = ne_m[:, 0].copy(), ne_m[:, 1].copy()
        n2, e2 = np.roll(n1, -1), np.roll(e1, -1)
        dn = n2 - n1
        slope = np.divide(e2 - e1, dn, out=np.zeros_like(dn), where=dn != 0.0)  # dn = 0: never crossed
        return cls(inclusion, math.nan, n1, e1, n2, slope)

    @classmethod
    def circle(cls, inclusion: bool, n_m: float, e_m: float, radius_m: float) -> Zone:
        """A circle zone."""
        centre = np.array([n_m]), np.array([e_m])
        return cls(inclusion, radius_m, *centre, np.empty(0), np.empty(0))

    def contains(self, n_m: float, e_m: float) -> bool:
        """Is (n, e) inside the zone (ray casting for a polygon)?"""
        if not math.isnan(self.radius_m):
            return math.hypot(n_m - self.n1[0], e_m - self.e1[0]) <= self.radius_m
        crosses = (self.n1 > n_m) != (self.n2 > n_m)
        left = e_m < self.e1 + (n_m - self.n1) * self.slope
        return bool(np.count_nonzero(crosses & left) & 1)


ToNe = Callable[[MissionItem], tuple[float, float, float]]


class Geofence:
    """The zones of one fence upload, and the breach test on the estimate."""

    def __init__(self, zones: Sequence[Zone]) -> None:
        self.zones = tuple(zones)
        self._has_inclusion = any(z.inclusion for z in self.zones)

    @classmethod
    def zones_from(cls, items: Sequence[MissionItem], to_ned: ToNe) -> Geofence:
        """The zones of validated fence ``items``, placed with ``to_ned`` (an item -> NED, m)."""
        zones: list[Zone] = []
        i = 0
        while i < len(items):
            item = items[i]
            if item.command == FenceCmd.RETURN_POINT:
                i += 1
                continue
            if item.command in _CIRCLE:
                n, e, _ = to_ned(item)
                zones.append(Zone.circle(item.command in _INCLUSION, n, e, float(item.param1)))
                i += 1
                continue
            count = int(item.param1)
            ne = np.array([to_ned(v)[:2] for v in items[i : i + count]], dtype=float)
            zones.append(Zone.polygon(item.command in _INCLUSION, ne))
            i += count
        return cls(zones)

    def outside(self, n_m: float, e_m: float) -> str:
        """Why (n, e) breaches the zones ("" when it does not)."""
        if self._has_inclusion and not any(z.contains(n_m, e_m) for z in self.zones if z.inclusion):
            return "outside the inclusion fence"
        if any(z.contains(n_m, e_m) for z in self.zones if not z.inclusion):
            return "inside an exclusion zone"
        return ""
