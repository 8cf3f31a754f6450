"""Mission domain types and their validation.

A `MissionItem` mirrors one MISSION_ITEM_INT: command, frame, param1..param4, the
position triple (`lat_deg`, `lon_deg`, `alt_m`; param5..param7 in non-global frames),
`current` and `autocontinue`. A `Mission` is the ordered items that go to the vehicle
(seq 0 is the first real item, PX4 style), the planned home (kept apart, never
uploaded), and the `.plan` geofence and rally points (`model.geofence`), each
uploaded as its own MAV_MISSION_TYPE.

Loaders check syntax; `find_problems` / `validate_mission` check meaning. Each problem
is a `MissionValidationError` naming the item index and the `MissionItem` field, so the
planner can mark the offending cell.

DO_JUMP (177) param1 is stored as the 0-based index of the target item (the uploaded
seq). The file formats translate: a `.waypoints` row number counts the home row, a
`.plan` refers to the target's `doJumpId`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from groundnav.model.geofence import GeoFence, RallyPoints


class MavFrame(IntEnum):
    """The MAV_FRAME values a mission item can use."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    LOCAL_OFFSET_NED = 7
    BODY_NED = 8
    BODY_OFFSET_NED = 9
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


#: Frames whose x/y are latitude/longitude (degE7 in MISSION_ITEM_INT).
GLOBAL_FRAMES = frozenset(
    {
        MavFrame.GLOBAL,
        MavFrame.GLOBAL_RELATIVE_ALT,
        MavFrame.GLOBAL_INT,
        MavFrame.GLOBAL_RELATIVE_ALT_INT,
        MavFrame.GLOBAL_TERRAIN_ALT,
        MavFrame.GLOBAL_TERRAIN_ALT_INT,
    }
)
#: Frames whose x/y are metres (metres * 1e4 in MISSION_ITEM_INT).
LOCAL_FRAMES = frozenset(
    {
        MavFrame.LOCAL_NED,
        MavFrame.LOCAL_ENU,
        MavFrame.LOCAL_OFFSET_NED,
        MavFrame.BODY_NED,
        MavFrame.BODY_OFFSET_NED,
    }
)


class MavCmd(IntEnum):
    """The MAV_CMD values the planner knows by name (any uint16 command is allowed)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_LOITER_TURNS = 18
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_LOITER_TO_ALT = 31
    NAV_SPLINE_WAYPOINT = 82
    NAV_DELAY = 93
    DO_JUMP = 177
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: which of the vehicle's lists a transfer addresses."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


#: Acceptance radius given to new waypoints, metres.
DEFAULT_ACCEPTANCE_RADIUS_M = 3.0


@dataclass(frozen=True, eq=False)
class MissionItem:
    """One mission item, as in MISSION_ITEM_INT but in user units.

    Equality treats NaN as a value (MAVLink's "unset"), so two items that both leave
    the yaw unset are equal.

    Attributes:
        command: MAV_CMD number.
        frame: MAV_FRAME number; decides the meaning of lat/lon/alt.
        param1: Command parameter 1 (NAV_WAYPOINT: hold time, s).
        param2: Command parameter 2 (NAV_WAYPOINT: acceptance radius, m).
        param3: Command parameter 3 (NAV_WAYPOINT: pass radius, m).
        param4: Command parameter 4 (NAV_WAYPOINT: yaw, deg; NaN = unchanged).
        lat_deg: Latitude, deg, in global frames; otherwise param5 (local: x, m).
        lon_deg: Longitude, deg, in global frames; otherwise param6 (local: y, m).
        alt_m: Altitude, m (reference set by the frame); otherwise param7.
        current: The item the vehicle should start from.
        autocontinue: Go on to the next item when this one completes.
    """

    command: int = MavCmd.NAV_WAYPOINT
    frame: int = MavFrame.GLOBAL_RELATIVE_ALT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    current: bool = False
    autocontinue: bool = True

    def _key(self) -> tuple[object, ...]:
        params = tuple(None if math.isnan(v) else v for v in self.params)
        return (self.command, self.frame, *params, self.current, self.autocontinue)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        """param1..param7 in MAVLink order (param5..7 are lat/lon/alt)."""
        return (
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.lat_deg,
            self.lon_deg,
            self.alt_m,
        )

    @classmethod
    def from_params(
        cls,
        command: int,
        frame: int,
        params: Sequence[float],
        *,
        current: bool = False,
        autocontinue: bool = True,
    ) -> MissionItem:
        """The item whose `params` are `params` (param1..param7, MAVLink order).

        Raises:
            ValueError: `params` does not hold exactly 7 numbers.
        """
        if len(params) != 7:
            raise ValueError(f"expected 7 params, got {len(params)}")
        p1, p2, p3, p4, lat_deg, lon_deg, alt_m = params
        return cls(command, frame, p1, p2, p3, p4, lat_deg, lon_deg, alt_m, current, autocontinue)


def waypoint(
    lat_deg: float,
    lon_deg: float,
    alt_rel_m: float,
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M,
    hold_s: float = 0.0,
    yaw_deg: float = math.nan,
) -> MissionItem:
    """A NAV_WAYPOINT at an altitude relative to home.

    Args:
        lat_deg: Latitude, deg.
        lon_deg: Longitude, deg.
        alt_rel_m: Altitude above home, m.
        acceptance_radius_m: Radius within which the waypoint counts as reached, m.
        hold_s: Hold time on arrival, s.
        yaw_deg: Heading on arrival, deg; NaN keeps the current heading.

    Returns:
        The item, in frame GLOBAL_RELATIVE_ALT.
    """
    return MissionItem(
        command=MavCmd.NAV_WAYPOINT,
        frame=MavFrame.GLOBAL_RELATIVE_ALT,
        param1=hold_s,
        param2=acceptance_radius_m,
        param4=yaw_deg,
        lat_deg=lat_deg,
        lon_deg=lon_deg,
        alt_m=alt_rel_m,
    )


def planned_home(lat_deg: float, lon_deg: float, alt_amsl_m: float) -> MissionItem:
    """The planned-home pseudo item (row 0 of a `.waypoints` file).

    Args:
        lat_deg: Latitude, deg.
        lon_deg: Longitude, deg.
        alt_amsl_m: Altitude above mean sea level, m.

    Returns:
        A NAV_WAYPOINT in frame GLOBAL flagged current, as ArduPilot and QGC write it.
    """
    return MissionItem(
        command=MavCmd.NAV_WAYPOINT,
        frame=MavFrame.GLOBAL,
        lat_deg=lat_deg,
        lon_deg=lon_deg,
        alt_m=alt_amsl_m,
        current=True,
    )


@dataclass(frozen=True)
class PlanMeta:
    """`.plan` settings with no MAVLink meaning, kept for a lossless round trip.

    Attributes:
        ground_station: Free text naming the writer.
        firmware_type: MAV_AUTOPILOT (12 = PX4).
        vehicle_type: MAV_TYPE (2 = quadrotor).
        cruise_speed_mps: Fixed-wing cruise speed, m/s.
        hover_speed_mps: Multicopter speed, m/s.
        global_plan_altitude_mode: QGC altitude mode of the plan (1 = relative).
    """

    ground_station: str = "groundnav"
    firmware_type: int = 12
    vehicle_type: int = 2
    cruise_speed_mps: float = 15.0
    hover_speed_mps: float = 5.0
    global_plan_altitude_mode: int = 1


def downloaded_plan_meta(items: Sequence[MissionItem], vehicle_cruise_mps: float | None) -> PlanMeta:
    """The `.plan` speeds of a mission read from a vehicle, which the mission protocol does not carry.

    As QGC does: the speed of the mission's first DO_CHANGE_SPEED, else the vehicle's
    cruise-speed parameter (PX4 MPC_XY_CRUISE), else `PlanMeta`'s defaults. A
    multicopter flies one speed, so cruise and hover speed are both set to it.

    Args:
        items: The downloaded items.
        vehicle_cruise_mps: The vehicle's cruise speed, m/s, or None if it was not read.
    """
    speed_mps = next(
        (
            item.param2
            for item in items
            if item.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0
        ),
        vehicle_cruise_mps,
    )
    if speed_mps is None or not (math.isfinite(speed_mps) and speed_mps > 0):
        return PlanMeta()
    return PlanMeta(cruise_speed_mps=float(speed_mps), hover_speed_mps=float(speed_mps))


@dataclass(frozen=True)
class Mission:
    """A mission plan: the uploadable items plus what travels with them in files.

    Attributes:
        items: Items in upload order; index i is uploaded as seq i.
        planned_home: The planned home position, or None; never uploaded.
        fence: The geofence (uploaded as MAV_MISSION_TYPE_FENCE), or None.
        rally: The rally points (MAV_MISSION_TYPE_RALLY), or None.
        meta: `.plan` settings kept for the round trip.
    """

    items: tuple[MissionItem, ...] = ()
    planned_home: MissionItem | None = None
    fence: GeoFence | None = None
    rally: RallyPoints | None = None
    meta: PlanMeta = field(default_factory=PlanMeta)


@dataclass(frozen=True)
class MissionLimits:
    """Bounds applied by `find_problems`.

    Attributes:
        alt_min_m: Lowest altitude above home or terrain accepted, m (frames 3, 6, 10, 11).
        alt_max_m: Highest altitude above home or terrain accepted, m.
        alt_amsl_min_m: Lowest altitude above mean sea level accepted, m (frames 0, 5).
        alt_amsl_max_m: Highest altitude above mean sea level accepted, m.
        max_items: Most items one mission may hold (seq is uint16).
    """

    alt_min_m: float = -500.0
    alt_max_m: float = 10000.0
    alt_amsl_min_m: float = -500.0
    alt_amsl_max_m: float = 10000.0
    max_items: int = 65535


class MissionValidationError(ValueError):
    """One problem in a mission, located by item and field.

    Attributes:
        item_index: Index into `Mission.items`, or None for the planned home or the
            mission as a whole.
        field: The `MissionItem` attribute at fault ("lat_deg", "param2", ...), or
            "planned_home" / "items" / "fence" / "rally" for mission-level problems.
        reason: What is wrong, in plain words.
        problems: Every problem found (this one first) when raised by
            `validate_mission`.
    """

    def __init__(self, item_index: int | None, field: str, reason: str) -> None:
        self.item_index = item_index
        self.field = field
        self.reason = reason
        self.problems: tuple[MissionValidationError, ...] = (self,)
        where = "mission" if item_index is None else f"item {item_index}"
        super().__init__(f"{where}, {field}: {reason}")


#: Commands whose lat/lon/alt are a position the vehicle goes to or acts at.
NAV_POSITION_COMMANDS = frozenset(
    {
        MavCmd.NAV_WAYPOINT,
        MavCmd.NAV_LOITER_UNLIM,
        MavCmd.NAV_LOITER_TURNS,
        MavCmd.NAV_LOITER_TIME,
        MavCmd.NAV_LAND,
        MavCmd.NAV_TAKEOFF,
        MavCmd.NAV_LOITER_TO_ALT,
        MavCmd.NAV_SPLINE_WAYPOINT,
    }
)

_FRAME_VALUES = frozenset(int(f) for f in MavFrame)


def _item_problems(
    item: MissionItem, index: int | None, n_items: int, limits: MissionLimits
) -> list[MissionValidationError]:
    problems: list[MissionValidationError] = []

    def bad(field_name: str, reason: str) -> None:
        problems.append(MissionValidationError(index, field_name, reason))

    if not 0 <= item.command <= 65535:
        bad("command", f"command {item.command} is outside 0..65535")
    if item.frame not in _FRAME_VALUES:
        bad("frame", f"unknown MAV_FRAME {item.frame}")
    # NaN is MAVLink's "unset / use default" marker for params; infinity is never valid.
    for name in ("param1", "param2", "param3", "param4"):
        if math.isinf(getattr(item, name)):
            bad(name, "must be finite (NaN means 'unset')")
    if item.frame in GLOBAL_FRAMES:
        if not (math.isfinite(item.lat_deg) and -90.0 <= item.lat_deg <= 90.0):
            bad("lat_deg", f"latitude {item.lat_deg} deg is outside -90..90")
        if not (math.isfinite(item.lon_deg) and -180.0 <= item.lon_deg <= 180.0):
            bad("lon_deg", f"longitude {item.lon_deg} deg is outside -180..180")
        if item.frame in (MavFrame.GLOBAL, MavFrame.GLOBAL_INT):
            low, high, ref = limits.alt_amsl_min_m, limits.alt_amsl_max_m, "AMSL"
        else:
            low, high, ref = limits.alt_min_m, limits.alt_max_m, "above home/terrain"
        if not (math.isfinite(item.alt_m) and low <= item.alt_m <= high):
            bad("alt_m", f"altitude {item.alt_m} m {ref} is outside {low:g}..{high:g} m")
    else:
        for name in ("lat_deg", "lon_deg", "alt_m"):
            if math.isinf(getattr(item, name)):
                bad(name, "must be finite (NaN means 'unset')")
    if item.command in NAV_POSITION_COMMANDS and item.frame not in GLOBAL_FRAMES | LOCAL_FRAMES:
        bad("frame", f"a positional command needs a global or local frame, not {item.frame}")
    # The planned home (index None) is a position, not a waypoint to reach.
    # 0 is MAVLink's "use the vehicle's NAV_ACC_RAD" (QGC writes it); otherwise > 0.
    radius = item.param2
    if item.command == MavCmd.NAV_WAYPOINT and index is not None and not (radius > 0.0 or radius == 0.0):
        bad(
            "param2",
            f"acceptance radius {radius} m must be > 0, or 0 for the vehicle's default "
            f"(NAV_ACC_RAD, {DEFAULT_ACCEPTANCE_RADIUS_M:g} m here)",
        )
    if item.command == MavCmd.DO_JUMP and index is not None:
        target = item.param1
        if not (math.isfinite(target) and target == int(target) and 0 <= target < n_items):
            bad("param1", f"jump target {target} is not an item index in 0..{n_items - 1}")
        elif int(target) == index:
            bad("param1", "a DO_JUMP cannot jump to itself")
        repeat = item.param2
        if not (math.isfinite(repeat) and repeat == int(repeat) and repeat >= -1):
            bad("param2", f"repeat count {repeat} must be an integer >= -1 (-1 = forever)")
    return problems


def find_problems(
    mission: Mission, limits: MissionLimits | None = None
) -> list[MissionValidationError]:
    """Every problem in a mission, in item order.

    Args:
        mission: The mission to check.
        limits: Bounds to apply; `MissionLimits()` when None.

    Returns:
        The problems, empty when the mission is valid.
    """
    limits = limits or MissionLimits()
    problems: list[MissionValidationError] = []
    n = len(mission.items)
    if n > limits.max_items:
        problems.append(
            MissionValidationError(None, "items", f"{n} items exceed the limit of {limits.max_items}")
        )
    if mission.planned_home is not None:
        for p in _item_problems(mission.planned_home, None, n, limits):
            problems.append(MissionValidationError(None, "planned_home", f"{p.field}: {p.reason}"))
    for index, item in enumerate(mission.items):
        problems.extend(_item_problems(item, index, n, limits))
    from groundnav.model.geofence import fence_problems, rally_problems

    if mission.fence is not None:
        problems += [MissionValidationError(None, "fence", reason) for reason in fence_problems(mission.fence)]
    if mission.rally is not None:
        problems += [MissionValidationError(None, "rally", reason) for reason in rally_problems(mission.rally)]
    return problems


def validate_mission(mission: Mission, limits: MissionLimits | None = None) -> Mission:
    """Check a mission and return it unchanged if it is valid.

    Args:
        mission: The mission to check.
        limits: Bounds to apply; `MissionLimits()` when None.

    Returns:
        The same mission.

    Raises:
        MissionValidationError: The first problem; its `problems` lists them all.
    """
    problems = find_problems(mission, limits)
    if problems:
        first = problems[0]
        first.problems = tuple(problems)
        raise first
    return mission


def is_item_index(value: float) -> bool:
    """True when a float parameter (a DO_JUMP target) holds a plausible item index.

    Past 2**31 a float no longer survives the +/-1 shift between file rows and
    item indices, and no mission is that long.
    """
    return math.isfinite(value) and value == int(value) and abs(value) < 2**31
