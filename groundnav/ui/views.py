"""Frozen view data the TUI shows: what one 10 Hz poll of a session returns.

Widgets render these and nothing else, so every screen can be driven by frozen
data in tests and snapshots. `groundnav/ui/live.py` builds them from the
ground-station core; tests build them by hand.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

#: Link states shown in the status line.
LINK_OFFLINE = "offline"  # no link opened: planning only
LINK_WAITING = "waiting"  # link open, no heartbeat seen yet
LINK_OK = "ok"
LINK_LOST = "lost"

#: MAV_SEVERITY names, indexed by value (0 = EMERGENCY ... 7 = DEBUG).
SEVERITY_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")


def quantized(value: float, ndigits: int) -> float:
    """A value rounded to what a widget shows; every non-finite value is the one `math.nan`.

    Widgets store their views rounded this way, so sensor noise below the display's
    resolution compares equal and costs no repaint (and NaN equals NaN: it is one object).
    """
    return round(value, ndigits) + 0.0 if math.isfinite(value) else math.nan  # + 0.0: no "-0.0"


@dataclass(frozen=True)
class StatusView:
    """The always-visible status line."""

    link_state: str = LINK_OFFLINE
    link_loss_pct: float = 0.0
    heartbeat_age_s: float = float("nan")
    mode: str = "-"
    armed: bool = False
    gps_fix_type: int = 0
    satellites: int = 0
    battery_v: float = float("nan")
    battery_pct: float = float("nan")
    estimator_grade: str = "unknown"  # "green" | "amber" | "red" | "unknown"
    wp_current: int = -1
    wp_total: int = 0
    wp_dist_m: float = float("nan")
    flight_time_s: float = 0.0
    #: The vehicle is still starting (HEARTBEAT MAV_STATE_BOOT): nothing else in the view means anything yet.
    booting: bool = False
    signing: str = "UNSIGNED"  # "signed" | "UNSIGNED" | "signed: no key" (groundnav.link.signing)
    #: The vehicle followed and how many are heard: the line names it when there are several.
    sysid: int = 0
    vehicles: int = 0
    #: The estimator the screens follow ("autopilot", "companion"), "" when the vehicle has only one.
    estimator_source: str = ""
    #: The vehicle reports a geofence breach (SYS_STATUS GEOFENCE enabled and unhealthy).
    fence_breached: bool = False


@dataclass(frozen=True)
class AttitudeView:
    """Vehicle attitude, radians."""

    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0


@dataclass(frozen=True)
class FlightView:
    """Position, altitude and speeds."""

    lat_deg: float = float("nan")
    lon_deg: float = float("nan")
    alt_rel_m: float = float("nan")
    alt_amsl_m: float = float("nan")
    groundspeed_mps: float = float("nan")
    climb_mps: float = float("nan")
    landed_state: str = "-"


@dataclass(frozen=True)
class MapView:
    """The local map in metres north/east of home (home is the origin)."""

    vehicle_ne_m: tuple[float, float] | None = None
    heading_rad: float = 0.0
    track_ne_m: tuple[tuple[float, float], ...] = ()
    waypoints_ne_m: tuple[tuple[float, float], ...] = ()
    acceptance_radius_m: tuple[float, ...] = ()
    current_wp: int = -1
    #: The vehicle's home (the map origin), deg; NaN until HOME_POSITION arrives.
    home_lat_deg: float = float("nan")
    home_lon_deg: float = float("nan")
    #: Geofence polygons as (inclusion, vertices north/east m), circles as (inclusion, n, e, radius m).
    fence_polygons_ne_m: tuple[tuple[bool, tuple[tuple[float, float], ...]], ...] = ()
    fence_circles_ne_m: tuple[tuple[bool, float, float, float], ...] = ()
    rally_ne_m: tuple[tuple[float, float], ...] = ()
    #: The vehicle reports a geofence breach: the map marks the vehicle and says so.
    fence_breached: bool = False


@dataclass(frozen=True)
class LogLine:
    """One vehicle or ground-station message."""

    t_s: float
    severity: int
    text: str


@dataclass(frozen=True)
class RatioView:
    """One aiding source's test ratio (dimensionless, 1.0 is the gate).

    Attributes:
        name: plain label ("Magnetometer").
        value: the worst raw ratio behind it.
        detail: the raw names and values ("mag_tr 0.40  mag_ratio 0.10"), "" when unknown.
        grade: "green" | "amber" | "red" by the model's rule and the config's thresholds, "unknown" for NaN.
    """

    name: str
    value: float
    detail: str = ""
    grade: str = "unknown"


@dataclass(frozen=True)
class SensorView:
    """One SYS_STATUS sensor: present, enabled, healthy."""

    name: str
    present: bool
    enabled: bool
    healthy: bool


@dataclass(frozen=True)
class EstimatorView:
    """One of a vehicle's estimators (autopilot, companion) on the health screen.

    Attributes:
        name: "autopilot", "companion", ... component: its MAVLink component id.
        followed: the screens show this one's attitude, position and details.
        grade: its own estimator grade ("green" | "amber" | "red").
        horizontal_m, vertical_m, attitude_deg: its difference from the autopilot's, NaN for the
            autopilot itself or when either estimate is missing or stale.
    """

    name: str
    component: int
    followed: bool
    grade: str
    horizontal_m: float = float("nan")
    vertical_m: float = float("nan")
    attitude_deg: float = float("nan")


@dataclass(frozen=True)
class HealthView:
    """Everything the health screen shows."""

    grade: str = "unknown"
    ratios: tuple[RatioView, ...] = ()
    flags: tuple[str, ...] = ()
    findings: tuple[str, ...] = ()
    sensors: tuple[SensorView, ...] = ()
    vibration_mps2: tuple[float, float, float] = (float("nan"),) * 3
    #: Per axis, by the model's rule and the config's thresholds ("unknown" without a level).
    vibration_grades: tuple[str, str, str] = ("unknown",) * 3
    clipping: tuple[int, int, int] = (0, 0, 0)
    arming_reasons: tuple[str, ...] = ()
    #: Innovation history per aiding-source value name, oldest first.
    innovations: tuple[tuple[str, tuple[float, ...]], ...] = ()
    #: Every estimator the vehicle carries, when it carries more than one.
    estimators: tuple[EstimatorView, ...] = ()


@dataclass(frozen=True)
class ParamView:
    """One vehicle parameter as last reported."""

    name: str
    value: float
    is_int: bool = False
    #: Allowed range when the session knows it (NaN = unknown).
    min_value: float = float("nan")
    max_value: float = float("nan")
    #: From the vehicle's parameter metadata ("" / NaN / empty when it has none).
    units: str = ""
    description: str = ""
    long_description: str = ""
    default: float = float("nan")
    decimals: int | None = None
    #: (value, meaning) of an enum parameter.
    values: tuple[tuple[int, str], ...] = ()


@dataclass(frozen=True)
class Snapshot:
    """One poll of a session: everything the screens render."""

    status: StatusView = field(default_factory=StatusView)
    attitude: AttitudeView = field(default_factory=AttitudeView)
    flight: FlightView = field(default_factory=FlightView)
    map: MapView = field(default_factory=MapView)
    health: HealthView = field(default_factory=HealthView)
    #: Total messages ever logged; the app appends those it has not shown yet.
    message_count: int = 0
    messages: tuple[LogLine, ...] = ()
    params: tuple[ParamView, ...] = ()
    params_expected: int = 0
    #: The followed vehicle's mission as downloaded when it was first heard (a `Mission`),
    #: and a count that changes with each such download, so the planner offers it once.
    vehicle_mission: object | None = None
    vehicle_mission_seq: int = 0
