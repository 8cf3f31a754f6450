"""Can the vehicle fly there? Distance and altitude limits on missions and repositions.

`check_item` judges an item on its own; these checks need where the vehicle and
its home are: a first waypoint or a leg farther than ``MIS_DIST_1WP`` (the
parameter older PX4 had; PX4 now only warns, we refuse), a position below the
ground (the world is flat at home altitude) or higher above home than
``GF_MAX_VER_DIST``. Each refusal carries the MAV_MISSION_RESULT of the field at
fault and a reason naming the item. Distances are great-circle on a sphere:
0.5 % is far finer than any limit here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from vehicle_sim.autopilot.mission import (
    POSITION_COMMANDS,
    RELATIVE_ALT_FRAMES,
    ItemProblem,
    MavCmd,
    MissionItem,
    MissionResult,
)

_EARTH_RADIUS_M = 6_371_008.8


@dataclass(frozen=True, slots=True)
class FlightLimits:
    """Where the vehicle is and how far and high it may go.

    Attributes:
        home_lat_deg, home_lon_deg, home_alt_amsl_m: home (also the ground).
        here_lat_deg, here_lon_deg: the vehicle's position now, None if unknown.
        max_leg_m: ``MIS_DIST_1WP``; 0 or less turns the distance checks off.
        ceiling_rel_m: ``GF_MAX_VER_DIST``, highest point above home, m.
    """

    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    here_lat_deg: float | None
    here_lon_deg: float | None
    max_leg_m: float
    ceiling_rel_m: float

    @classmethod
    def from_params(
        cls,
        params: Mapping[str, float],
        home: tuple[float, float, float],
        here: tuple[float, float] | None,
    ) -> FlightLimits:
        """Limits from the parameter table, home (lat, lon, alt AMSL) and the position now."""
        here_lat, here_lon = here if here is not None else (None, None)
        return cls(*home, here_lat, here_lon, float(params["MIS_DIST_1WP"]), float(params["GF_MAX_VER_DIST"]))


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Great-circle distance, m (haversine)."""
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dp, dl = p2 - p1, math.radians(lon2_deg - lon1_deg)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2.0 * _EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))


def altitude_problem(alt_amsl_m: float, limits: FlightLimits) -> str | None:
    """Why an altitude cannot be flown (below the ground, above the ceiling), or None."""
    rel = alt_amsl_m - limits.home_alt_amsl_m
    if rel < 0.0:
        return f"altitude {alt_amsl_m:.1f} m AMSL is {-rel:.1f} m below the ground"
    if rel > limits.ceiling_rel_m:
        return f"altitude {rel:.1f} m above home is over the ceiling GF_MAX_VER_DIST {limits.ceiling_rel_m:g} m"
    return None


def distance_problem(from_deg: tuple[float, float], to_deg: tuple[float, float], what: str, limits: FlightLimits) -> str | None:
    """Why ``to`` is too far from ``from`` (more than MIS_DIST_1WP), or None."""
    if limits.max_leg_m <= 0.0:
        return None
    d = distance_m(*from_deg, *to_deg)
    if d > limits.max_leg_m:
        return f"{what} {d / 1000.0:.1f} km away, over MIS_DIST_1WP {limits.max_leg_m:g} m"
    return None


def _position(item: MissionItem) -> tuple[float, float] | None:
    """The item's lat/lon, None when it has none (not a NAV item, or 0,0 = here)."""
    if item.command not in POSITION_COMMANDS or (item.x == 0 and item.y == 0):
        return None
    return item.lat_deg, item.lon_deg


def _alt_amsl_m(item: MissionItem, limits: FlightLimits) -> float | None:
    if item.command not in POSITION_COMMANDS or item.command == MavCmd.NAV_LAND or math.isnan(item.z):
        return None  # NAV_LAND lands on the ground below, whatever z says
    return item.z + limits.home_alt_amsl_m if item.frame in RELATIVE_ALT_FRAMES else item.z


def check_feasible(items: Sequence[MissionItem], limits: FlightLimits) -> ItemProblem | None:
    """The first item the vehicle cannot fly from where it is, or None.

    The first positioned item is measured from the vehicle (from home when its
    position is unknown), every later one from the positioned item before it.
    """
    previous = (
        (limits.here_lat_deg, limits.here_lon_deg)
        if limits.here_lat_deg is not None and limits.here_lon_deg is not None
        else (limits.home_lat_deg, limits.home_lon_deg)
    )
    first = True
    for item in items:
        alt = _alt_amsl_m(item, limits)
        if alt is not None:
            reason = altitude_problem(alt, limits)
            if reason is not None:
                return ItemProblem(item.seq, MissionResult.INVALID_PARAM7, f"item {item.seq}: {reason}")
        position = _position(item)
        if position is None:
            continue
        what = "first waypoint" if first else "leg from the previous waypoint"
        reason = distance_problem(previous, position, what, limits)
        if reason is not None:
            return ItemProblem(item.seq, MissionResult.INVALID_PARAM5_X, f"item {item.seq}: {reason}")
        previous, first = position, False
    return None
