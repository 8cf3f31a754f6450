"""What the autopilot tells the outside: command results, events, and the state snapshot.

All frozen: the MAVLink layer and `simulate` read them without reaching into the
autopilot. Enum values are the PX4 and MAVLink ones (PX4 main/sub modes,
MAV_RESULT, MAV_LANDED_STATE, MISSION_STATE, MAV_SEVERITY) so they go on the
wire unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum


class _Px4Numbers:
    """PX4's (main mode, sub mode) numbering, shared by `Px4Mode` and `FlightMode`."""

    value: tuple[int, int]

    @property
    def main(self) -> int:
        """PX4 main mode number (4 = AUTO)."""
        return self.value[0]

    @property
    def sub(self) -> int:
        """PX4 AUTO sub-mode number (0 outside AUTO)."""
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT ``custom_mode``: main << 16 | sub << 24 (PX4 ``px4_custom_mode.h``)."""
        return (self.main << 16) | (self.sub << 24)


class Px4Mode(_Px4Numbers, Enum):
    """Every PX4 mode as (main mode, sub mode): the one table of PX4 mode numbers."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)

    @classmethod
    def from_numbers(cls, main: int, sub: int) -> Px4Mode | None:
        """The mode for PX4 main/sub numbers, as PX4 reads them.

        AUTO sub 0 means MISSION and POSCTL.SLOW (3, 2) flies as POSCTL here.

        Returns:
            The mode, or None for numbers that name no PX4 mode.
        """
        if main == 4 and sub == 0:
            return cls.AUTO_MISSION
        if main == 3 and sub == 2:
            return cls.POSCTL
        return next((mode for mode in cls if mode.value == (main, sub)), None)


class FlightMode(_Px4Numbers, Enum):
    """The modes this autopilot flies, valued as their `Px4Mode` (main mode, sub mode)."""

    HOLD = Px4Mode.AUTO_LOITER.value
    TAKEOFF = Px4Mode.AUTO_TAKEOFF.value
    MISSION = Px4Mode.AUTO_MISSION.value
    RTL = Px4Mode.AUTO_RTL.value
    LAND = Px4Mode.AUTO_LAND.value

    @classmethod
    def from_px4(cls, main: int, sub: int) -> FlightMode | None:
        """The mode for PX4 main/sub numbers (`Px4Mode.from_numbers`), else None."""
        px4 = Px4Mode.from_numbers(main, sub)
        return next((mode for mode in cls if px4 is not None and mode.value == px4.value), None)


class MavResult(IntEnum):
    """MAV_RESULT of a command."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class LandedState(IntEnum):
    """MAV_LANDED_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class MissionState(IntEnum):
    """MISSION_STATE as MISSION_CURRENT carries it."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


class Severity(IntEnum):
    """MAV_SEVERITY of a STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class EventKind(Enum):
    """What an `Event` reports."""

    MODE_CHANGED = "mode_changed"
    ARMED = "armed"
    DISARMED = "disarmed"
    COMMAND_REFUSED = "command_refused"
    TAKEOFF = "takeoff"
    LANDED = "landed"
    ITEM_REACHED = "item_reached"
    MISSION_FINISHED = "mission_finished"
    FAILSAFE = "failsafe"
    WARNING = "warning"


@dataclass(frozen=True, slots=True)
class CommandResult:
    """Outcome of a command method.

    Attributes:
        result: the MAV_RESULT for the COMMAND_ACK.
        reason: empty when accepted; else the whole STATUSTEXT line, naming the
            action ("Disarming denied: not landed").
    """

    result: MavResult
    reason: str = ""

    @property
    def accepted(self) -> bool:
        """True when the command was carried out or started."""
        return self.result == MavResult.ACCEPTED


ACCEPTED = CommandResult(MavResult.ACCEPTED)


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened, in order; the MAVLink layer turns these into STATUSTEXT
    (and MISSION_ITEM_REACHED for ITEM_REACHED).

    Attributes:
        t_s: flight-computer time, s.
        kind: what happened.
        severity: MAV_SEVERITY for STATUSTEXT.
        text: human-readable line.
        seq: the mission item for ITEM_REACHED / MISSION_FINISHED, else -1.
    """

    t_s: float
    kind: EventKind
    severity: Severity
    text: str
    seq: int = -1


@dataclass(frozen=True, slots=True)
class HomePosition:
    """Home, set at arming.

    Attributes:
        lat_deg, lon_deg, alt_amsl_m: geodetic home (NaN before the estimator has an origin).
        pos_ned_m: home in the estimator's NED frame, m.
    """

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    pos_ned_m: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class BatteryState:
    """Battery as the flight computer measures it.

    Attributes:
        voltage_v: pack voltage, V.
        current_a: current draw, A.
        remaining: state of charge 0..1.
    """

    voltage_v: float
    current_a: float
    remaining: float


@dataclass(frozen=True, slots=True)
class AutopilotStatus:
    """The vehicle state the MAVLink layer streams (HEARTBEAT, EXTENDED_SYS_STATE,
    MISSION_CURRENT, HOME_POSITION, SYS_STATUS).

    Attributes:
        t_s: time of the last autopilot tick, s.
        mode: current flight mode.
        armed: motors armed.
        landed_state: MAV_LANDED_STATE.
        mission_seq: current mission item (0 when there is none).
        mission_total: number of items (0 = no mission; MISSION_CURRENT sends 65535).
        mission_state: MISSION_STATE.
        mission_active: the vehicle is executing the mission (MISSION_CURRENT.mission_mode 1).
        last_reached_seq: last item reached, -1 if none.
        home: home position, None before the first arming.
        battery: last battery reading, None without one.
        failsafe: names of the active failsafes (empty when none).
        arm_ready: the arming checks pass now.
        arm_refusal: why arming would be refused ("" when ready).
        event_count: events so far (for `Autopilot.events_since`).
        fence_enabled: the geofence is in force (GF_ACTION not 0).
        fence_breach: why the estimate breaches the geofence ("" when it does not).
    """

    t_s: float
    mode: FlightMode
    armed: bool
    landed_state: LandedState
    mission_seq: int
    mission_total: int
    mission_state: MissionState
    mission_active: bool
    last_reached_seq: int
    home: HomePosition | None
    battery: BatteryState | None
    failsafe: tuple[str, ...]
    arm_ready: bool
    arm_refusal: str
    event_count: int
    fence_enabled: bool = False
    fence_breach: str = ""
