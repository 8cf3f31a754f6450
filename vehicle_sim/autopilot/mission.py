"""Mission items as the vehicle stores them, and their validation before flight.

`MissionItem` mirrors MISSION_ITEM_INT field for field, so the MAVLink mission
service builds one per received message and hands the validated list to
`Autopilot.set_mission`. `check_item` / `check_mission` refuse what the executor
cannot fly, with the MAV_MISSION_RESULT code the mission service puts in its
MISSION_ACK and a one-line reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class MavCmd(IntEnum):
    """The MAV_CMD values the mission executor knows (common.xml numbers)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_DELAY = 93
    DO_CHANGE_SPEED = 178
    DO_SET_CAM_TRIGG_DIST = 206
    DO_GIMBAL_MANAGER_PITCHYAW = 1000
    DO_GIMBAL_MANAGER_CONFIGURE = 1001
    IMAGE_START_CAPTURE = 2000
    IMAGE_STOP_CAPTURE = 2001
    VIDEO_START_CAPTURE = 2500
    VIDEO_STOP_CAPTURE = 2501


class MavFrame(IntEnum):
    """The MAV_FRAME values accepted in a mission (PX4's set)."""

    GLOBAL = 0
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT, the code a MISSION_ACK carries."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


#: Items with a position the executor flies to (x/y/z are lat/lon/alt).
POSITION_COMMANDS = frozenset(
    {MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND}
)
#: Items accepted and skipped at once (camera and gimbal: no payload on board).
SKIPPED_COMMANDS = frozenset(
    {
        MavCmd.DO_SET_CAM_TRIGG_DIST,
        MavCmd.DO_GIMBAL_MANAGER_PITCHYAW,
        MavCmd.DO_GIMBAL_MANAGER_CONFIGURE,
        MavCmd.IMAGE_START_CAPTURE,
        MavCmd.IMAGE_STOP_CAPTURE,
        MavCmd.VIDEO_START_CAPTURE,
        MavCmd.VIDEO_STOP_CAPTURE,
    }
)
SUPPORTED_COMMANDS = frozenset(MavCmd)
POSITION_FRAMES = frozenset(
    {
        MavFrame.GLOBAL,
        MavFrame.GLOBAL_RELATIVE_ALT,
        MavFrame.GLOBAL_INT,
        MavFrame.GLOBAL_RELATIVE_ALT_INT,
    }
)
RELATIVE_ALT_FRAMES = frozenset({MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT})
#: Largest mission the vehicle stores (MISSION_COUNT above this gets NO_SPACE).
MAX_MISSION_ITEMS = 500
#: Altitudes further than this from home are refused as typos (m).
MAX_ALT_OFFSET_M = 10_000.0


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One stored mission item, the fields of MISSION_ITEM_INT.

    Attributes:
        seq: index in the mission, from 0.
        frame: MAV_FRAME of x/y/z.
        command: MAV_CMD.
        current: 1 on the item to start from, else 0.
        autocontinue: 1 to go on to the next item automatically.
        param1..param4: command parameters (NaN = unset, as MAVSDK sends them).
        x: latitude, degrees * 1e7 (positional items), else a command value.
        y: longitude, degrees * 1e7.
        z: altitude, m (relative to home in the relative frames, else AMSL).
        mission_type: MAV_MISSION_TYPE (0 = mission).
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = math.nan
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = 0

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees."""
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees."""
        return self.y * 1e-7

    @classmethod
    def waypoint(
        cls,
        seq: int,
        lat_deg: float,
        lon_deg: float,
        alt_rel_m: float,
        hold_s: float = 0.0,
        acceptance_radius_m: float = 0.0,
        yaw_deg: float = math.nan,
    ) -> MissionItem:
        """A NAV_WAYPOINT at a height above home (frame GLOBAL_RELATIVE_ALT_INT)."""
        return cls(
            seq=seq,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            command=MavCmd.NAV_WAYPOINT,
            current=int(seq == 0),
            param1=hold_s,
            param2=acceptance_radius_m,
            param3=0.0,
            param4=yaw_deg,
            x=round(lat_deg * 1e7),
            y=round(lon_deg * 1e7),
            z=alt_rel_m,
        )


@dataclass(frozen=True, slots=True)
class ItemProblem:
    """Why an item was refused.

    Attributes:
        seq: the refused item's seq.
        result: the MISSION_ACK code for it.
        reason: one line for STATUSTEXT and logs.
    """

    seq: int
    result: MissionResult
    reason: str


def _finite(v: float) -> bool:
    return math.isfinite(v)


def check_item(item: MissionItem) -> ItemProblem | None:
    """Check one item on its own; None when the executor can fly it.

    Args:
        item: the item as received.

    Returns:
        The first problem found, or None.
    """

    def bad(result: MissionResult, reason: str) -> ItemProblem:
        return ItemProblem(item.seq, result, f"item {item.seq}: {reason}")

    if item.mission_type != 0:
        return bad(MissionResult.UNSUPPORTED, f"mission type {item.mission_type} is not a mission")
    if item.command not in SUPPORTED_COMMANDS:
        return bad(MissionResult.UNSUPPORTED, f"command {item.command} not supported")
    cmd = MavCmd(item.command)
    for n, value in enumerate((item.param1, item.param2, item.param3, item.param4, item.z), start=1):
        if math.isinf(value):
            code = MissionResult.INVALID_PARAM7 if n == 5 else MissionResult(MissionResult.INVALID_PARAM1 + n - 1)
            return bad(code, f"{cmd.name} param{7 if n == 5 else n} is {value}")
    if cmd in POSITION_COMMANDS:
        if item.frame not in POSITION_FRAMES:
            return bad(MissionResult.UNSUPPORTED_FRAME, f"frame {item.frame} for {cmd.name}")
        lat_deg, lon_deg = item.lat_deg, item.lon_deg
        if not -90.0 <= lat_deg <= 90.0:
            return bad(MissionResult.INVALID_PARAM5_X, f"latitude {lat_deg:.7f} out of range")
        if not -180.0 <= lon_deg <= 180.0:
            return bad(MissionResult.INVALID_PARAM6_Y, f"longitude {lon_deg:.7f} out of range")
        # NAV_TAKEOFF and NAV_LAND may leave the position (0, 0 = here) and z
        # unset; the executor fills them in.
        if item.x == 0 and item.y == 0 and cmd in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME):
            return bad(MissionResult.INVALID_PARAM5_X, "position 0,0 (unset)")
        z_required = cmd in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME)
        if (z_required and not _finite(item.z)) or (
            _finite(item.z) and abs(item.z) > MAX_ALT_OFFSET_M
        ):
            return bad(MissionResult.INVALID_PARAM7, f"altitude {item.z} invalid")
    elif item.frame not in (MavFrame.MISSION, *POSITION_FRAMES):
        return bad(MissionResult.UNSUPPORTED_FRAME, f"frame {item.frame} for {cmd.name}")
    if cmd == MavCmd.NAV_WAYPOINT:
        # NaN means "unset" (default) for hold time and radius; +-inf or < 0 is an error.
        if not math.isnan(item.param1) and not (_finite(item.param1) and item.param1 >= 0.0):
            return bad(MissionResult.INVALID_PARAM1, f"hold time {item.param1} s invalid")
        if not math.isnan(item.param2) and not (_finite(item.param2) and item.param2 >= 0.0):
            return bad(MissionResult.INVALID_PARAM2, f"acceptance radius {item.param2} m invalid")
    if cmd == MavCmd.NAV_LOITER_TIME and not (_finite(item.param1) and item.param1 >= 0.0):
        return bad(MissionResult.INVALID_PARAM1, f"loiter time {item.param1} s invalid")
    if cmd == MavCmd.NAV_DELAY and not (_finite(item.param1) and item.param1 >= 0.0):
        return bad(MissionResult.INVALID_PARAM1, f"delay {item.param1} s invalid")
    if cmd == MavCmd.DO_CHANGE_SPEED:
        return _check_speed_change(item, bad)
    return None


#: DO_CHANGE_SPEED param2 values that are not speeds: -1 no change, -2 the default.
SPEED_NO_CHANGE, SPEED_DEFAULT = -1.0, -2.0


def speed_limit_mps(speed_type: int) -> float:
    """The airframe's limit for a DO_CHANGE_SPEED type (0/1 horizontal, 2 climb, 3 descent), m/s.

    The largest value its speed-limit parameter accepts: what the airframe can
    fly at all (the executor then keeps to the parameter's current value).
    """
    from vehicle_sim.autopilot.params import ParamStore

    name = {2: "MPC_Z_VEL_MAX_UP", 3: "MPC_Z_VEL_MAX_DN"}.get(speed_type, "MPC_XY_VEL_MAX")
    return ParamStore.spec(name).max


def _check_speed_change(item: MissionItem, bad) -> ItemProblem | None:
    speed_type, speed = item.param1, item.param2
    if not (_finite(speed_type) and speed_type in (0.0, 1.0, 2.0, 3.0)):
        return bad(MissionResult.INVALID_PARAM1, f"speed type {speed_type} is not 0-3")
    if speed in (SPEED_NO_CHANGE, SPEED_DEFAULT):
        return None
    limit = speed_limit_mps(int(speed_type))
    if not (_finite(speed) and 0.0 < speed <= limit):
        return bad(MissionResult.INVALID_PARAM2, f"speed {speed} m/s outside (0, {limit:g}]")
    return None


def check_mission(items: Sequence[MissionItem]) -> ItemProblem | None:
    """Check a whole mission: sequence numbers and every item.

    Args:
        items: the mission in seq order.

    Returns:
        The first problem found, or None when the mission can be flown.
    """
    if len(items) > MAX_MISSION_ITEMS:
        return ItemProblem(
            len(items) - 1, MissionResult.NO_SPACE, f"{len(items)} items > {MAX_MISSION_ITEMS}"
        )
    for i, item in enumerate(items):
        if item.seq != i:
            return ItemProblem(
                item.seq, MissionResult.INVALID_SEQUENCE, f"item {i} has seq {item.seq}"
            )
        problem = check_item(item)
        if problem is not None:
            return problem
    return None


def paper_loop(
    home_lat_deg: float,
    home_lon_deg: float,
    side_m: float = 30.0,
    alt_rel_m: float = 5.0,
    speed_mps: float = 2.0,
    acceptance_radius_m: float = 3.0,
    return_home: bool = True,
) -> tuple[MissionItem, ...]:
    """The paper's waypoint loop: a square north, east, south, west back over home.

    Args:
        home_lat_deg, home_lon_deg: the start corner.
        side_m: side length, m (30 m: about 65 s a lap at 2 m/s).
        alt_rel_m: height above home, m.
        speed_mps: cruise speed (a DO_CHANGE_SPEED item first).
        acceptance_radius_m: every waypoint's radius (the paper's 3 m).
        return_home: end with NAV_RETURN_TO_LAUNCH (climb, return, land).

    Returns:
        The items, seq from 0.
    """
    from vehicle_sim import geodesy  # mission types stay importable without pymap3d

    home = geodesy.Home(home_lat_deg, home_lon_deg, 0.0)
    items = [MissionItem(0, MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, 1, 1, 1.0, speed_mps, -1.0, 0.0)]
    for n, e in ((side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)):
        lat, lon, _ = geodesy.ned_to_geodetic(np.array([n, e, 0.0]), home)
        items.append(
            MissionItem.waypoint(len(items), lat, lon, alt_rel_m, acceptance_radius_m=acceptance_radius_m)
        )
    if return_home:
        items.append(
            MissionItem(len(items), MavFrame.MISSION, MavCmd.NAV_RETURN_TO_LAUNCH, 0, 1,
                        math.nan, math.nan, math.nan, math.nan)
        )
    return tuple(items)
