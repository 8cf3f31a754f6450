"""Scenarios: the wind and the scheduled faults of one run, loadable from TOML.

A scenario file looks like this (every key optional; see the dataclasses)::

    name = "loop_gust_gps_loss"
    description = "30 m square, 2 m/s breeze, a gust at 30 s, GPS lost 60-90 s"

    [wind]
    mean_speed_mps = 2.0
    mean_from_deg = 45.0          # blowing from the north-east
    turbulence = "dryden"         # "none" | "gauss_markov" | "dryden"
    [[wind.gusts]]                # 1 - cos gust events
    t_start_s = 30.0
    duration_s = 2.0
    amplitude_mps = 1.5

    [world]
    profile = "paper"             # "paper" (the paper's clean sensors) | "realistic"

    [[faults.gps_loss]]
    t_start_s = 60.0
    t_end_s = 90.0
    [[faults.gps_jump]]
    t_s = 120.0
    duration_s = 5.0
    offset_m = 10.0
    bearing_deg = 90.0            # the jump points east
    [[faults.gps_degraded]]       # a poor fix: extra noise, eph 5 m
    t_start_s = 100.0
    t_end_s = 130.0
    [[faults.mag_disturbance]]
    t_start_s = 150.0
    t_end_s = 170.0
    axis = "x"
    magnitude_gauss = 0.15
    [[faults.mag_anomaly]]        # a place, not a time: steel near the flight path
    north_m = 15.0
    east_m = 0.0
    radius_m = 3.0                # the field falls as (1 + (d / radius)^2)^-1.5
    field_ned_gauss = [0.05, -0.03, 0.02]
    [[faults.baro_spike]]
    t_s = 200.0
    duration_s = 1.0
    magnitude_m = 5.0
    [[faults.flow_dropout]]
    t_start_s = 220.0
    t_end_s = 230.0

The world applies the faults (`vehicle_sim.world.world.World`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from vehicle_sim.world.config import ConfigError, check, load_toml
from vehicle_sim.world.wind import GustEvent, WindConfig

__all__ = [
    "BaroSpike",
    "Faults",
    "FlowDropout",
    "GpsDegraded",
    "GpsJump",
    "GpsLoss",
    "GustEvent",
    "MagAnomaly",
    "MagDisturbance",
    "Scenario",
    "ScenarioWorld",
    "WindConfig",
    "load_scenario",
    "shipped_scenarios",
]

BODY_AXES = ("x", "y", "z")
#: The world profiles (`vehicle_sim.world.world.WorldConfig.for_profile`): "paper" is the
#: paper's sensors, "realistic" adds vibration, motor interference and a real receiver's GPS.
WORLD_PROFILES = ("paper", "realistic")


def check_world_profile(name: str) -> str:
    """``name`` if it is a world profile, else `ConfigError` listing them."""
    if name not in WORLD_PROFILES:
        raise ConfigError(f"unknown world profile {name!r} (known: {', '.join(WORLD_PROFILES)})")
    return name


@dataclass(frozen=True, slots=True)
class ScenarioWorld:
    """The ``[world]`` table: which sensor world the scenario flies in."""

    profile: str = "paper"

    def __post_init__(self) -> None:
        known = ", ".join(WORLD_PROFILES)
        check(self.profile in WORLD_PROFILES, "profile", f"must be one of {known}, got {self.profile!r}")


@dataclass(frozen=True, slots=True)
class GpsLoss:
    """No fix from t_start_s to t_end_s (the receiver reports fix type 0)."""

    t_start_s: float = 0.0
    t_end_s: float = 30.0

    def __post_init__(self) -> None:
        check(self.t_end_s > self.t_start_s, "t_end_s", "must be > t_start_s")


@dataclass(frozen=True, slots=True)
class GpsJump:
    """The reported position jumps by offset_m towards bearing_deg for duration_s from t_s.

    Attributes:
        t_s: start (epoch time), s.
        duration_s: how long the jump lasts, s.
        offset_m: horizontal jump, m.
        bearing_deg: its direction, degrees clockwise from north.
        vertical_m: vertical jump (down positive), m.
    """

    t_s: float = 0.0
    duration_s: float = 5.0
    offset_m: float = 10.0
    bearing_deg: float = 0.0
    vertical_m: float = 0.0

    def __post_init__(self) -> None:
        check(self.duration_s > 0.0, "duration_s", "must be > 0")


@dataclass(frozen=True, slots=True)
class GpsDegraded:
    """A poor fix from t_start_s to t_end_s: extra white noise and the accuracy it reports.

    Attributes:
        t_start_s, t_end_s: the window (epoch time), s.
        extra_noise_horizontal_m, extra_noise_vertical_m: added white position noise, 1 sigma, m.
        extra_vel_noise_mps: added white velocity noise per axis, 1 sigma, m/s.
        eph_m, epv_m, sacc_mps: reported accuracies.
        satellites: reported satellites used.
    """

    t_start_s: float = 0.0
    t_end_s: float = 30.0
    extra_noise_horizontal_m: float = 3.0
    extra_noise_vertical_m: float = 5.0
    extra_vel_noise_mps: float = 0.3
    eph_m: float = 5.0
    epv_m: float = 8.0
    sacc_mps: float = 0.6
    satellites: int = 6

    def __post_init__(self) -> None:
        check(self.t_end_s > self.t_start_s, "t_end_s", "must be > t_start_s")
        for name in ("extra_noise_horizontal_m", "extra_noise_vertical_m", "extra_vel_noise_mps"):
            check(getattr(self, name) >= 0.0, name, "must be >= 0")


@dataclass(frozen=True, slots=True)
class MagDisturbance:
    """A field step of magnitude_gauss along a body axis from t_start_s to t_end_s."""

    t_start_s: float = 0.0
    t_end_s: float = 20.0
    axis: str = "x"
    magnitude_gauss: float = 0.15

    def __post_init__(self) -> None:
        check(self.t_end_s > self.t_start_s, "t_end_s", "must be > t_start_s")
        check(self.axis in BODY_AXES, "axis", f"must be one of x, y, z, got {self.axis!r}")


@dataclass(frozen=True, slots=True)
class MagAnomaly:
    """A local magnetic anomaly (steel, a buried pipe, a power-line pylon) at a place about home.

    The field it adds is field_ned_gauss at its centre and falls off like a dipole's,
    (1 + (d / radius_m)^2)^-1.5 at distance d, so it matters only within a few radii.

    Attributes:
        north_m, east_m, down_m: centre, NED about home, m (down 0: at the ground).
        radius_m: core size, m.
        field_ned_gauss: the field added at the centre, NED, gauss.
    """

    north_m: float = 0.0
    east_m: float = 0.0
    down_m: float = 0.0
    radius_m: float = 3.0
    field_ned_gauss: tuple[float, float, float] = (0.05, 0.0, 0.0)

    def __post_init__(self) -> None:
        check(self.radius_m > 0.0, "radius_m", f"must be > 0, got {self.radius_m}")
        check(all(abs(b) <= 2.0 for b in self.field_ned_gauss), "field_ned_gauss", "must be within +-2 G per axis")


@dataclass(frozen=True, slots=True)
class BaroSpike:
    """The baro reads magnitude_m high for duration_s from t_s."""

    t_s: float = 0.0
    duration_s: float = 1.0
    magnitude_m: float = 5.0

    def __post_init__(self) -> None:
        check(self.duration_s > 0.0, "duration_s", "must be > 0")


@dataclass(frozen=True, slots=True)
class FlowDropout:
    """Flow quality 0 (no flow) from t_start_s to t_end_s."""

    t_start_s: float = 0.0
    t_end_s: float = 10.0

    def __post_init__(self) -> None:
        check(self.t_end_s > self.t_start_s, "t_end_s", "must be > t_start_s")


@dataclass(frozen=True, slots=True)
class Faults:
    """Scheduled sensor faults; times on the flight computer's clock, s."""

    gps_loss: tuple[GpsLoss, ...] = ()
    gps_jump: tuple[GpsJump, ...] = ()
    gps_degraded: tuple[GpsDegraded, ...] = ()
    mag_disturbance: tuple[MagDisturbance, ...] = ()
    mag_anomaly: tuple[MagAnomaly, ...] = ()
    baro_spike: tuple[BaroSpike, ...] = ()
    flow_dropout: tuple[FlowDropout, ...] = ()


@dataclass(frozen=True, slots=True)
class Scenario:
    """What happens to the vehicle in one run besides its own flying.

    Attributes:
        name: short identifier.
        description: one line for reports.
        wind: mean wind, turbulence and gust events.
        faults: scheduled sensor faults.
        world: the world profile (the sensor models `World` builds when given no config).
    """

    name: str = "calm"
    description: str = "still air, no faults"
    wind: WindConfig = field(default_factory=WindConfig)
    faults: Faults = field(default_factory=Faults)
    world: ScenarioWorld = field(default_factory=ScenarioWorld)

    def with_profile(self, profile: str | None) -> Scenario:
        """This scenario in world profile ``profile`` (None: unchanged); `ConfigError` if unknown."""
        if profile is None:
            return self
        return dataclasses.replace(self, world=ScenarioWorld(check_world_profile(profile)))


#: Where the shipped scenario files live.
SHIPPED_DIR = Path(__file__).parent / "world" / "scenarios"


def shipped_scenarios() -> dict[str, Path]:
    """The shipped scenario files by name (file stem)."""
    return {p.stem: p for p in sorted(SHIPPED_DIR.glob("*.toml"))}


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Read a scenario TOML file, or a shipped scenario by name (e.g. ``"loop_gust"``).

    Raises:
        vehicle_sim.world.config.ConfigError: naming the file and the offending key,
            or the unknown name.
    """
    path = Path(path_or_name)
    if not path.exists():
        shipped = shipped_scenarios()
        if str(path_or_name) in shipped:
            path = shipped[str(path_or_name)]
        elif path.suffix != ".toml":
            raise ConfigError(
                f"no scenario file {path} and no shipped scenario named {path_or_name!r} (shipped: {', '.join(shipped)})"
            )
    return load_toml(Scenario, path)
