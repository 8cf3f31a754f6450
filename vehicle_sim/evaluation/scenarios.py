"""The scenarios `vehicle-sim eval` flies: built-in names, scenario files and mission files.

A scenario file (``missions/scenarios/*.toml``) names a mission file, the wind
and faults (the `vehicle_sim.scenario` keys), the run length, parameter
overrides, an optional operator script and harness-side disturbances::

    name = "gps-outage"
    description = "hover at 5 m, GPS lost 60 s"
    mission = "../hover.waypoints"   # relative to this file; omit to take off and hold
    duration_s = 200.0
    hover = true                     # score the hold against its setpoint
    [params]
    COM_GPS_LOSS_T = 120.0
    [[commands]]                     # default: start the mission (or take off) when ready
    t_s = 0.0
    action = "takeoff"               # takeoff | start_mission | hold | land | rtl | disarm
    retry_until_accepted = true
    [harness]                        # see `recorder.HarnessDisturbance`
    initial_yaw_error_deg = 60.0
    [wind]
    mean_speed_mps = 3.0
    [[faults.gps_loss]]
    t_start_s = 60.0
    t_end_s = 120.0
    [world]
    profile = "paper"                # or "realistic"; `vehicle-sim eval --world-profile` overrides it
    [realistic_wind]                 # the wind on the realistic profile (default: [wind])
    mean_speed_mps = 3.0

`resolve("hover")` finds ``missions/scenarios/hover.toml``; any other argument
is a path to a scenario ``.toml`` or to a ``.plan`` / ``.waypoints`` mission,
which is flown in a light breeze with `PATH_DEFAULTS`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from vehicle_sim.autopilot.mission import MavCmd, MissionItem
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.evaluation.mission_file import MissionFileError, read_mission_file
from vehicle_sim.evaluation.recorder import HarnessDisturbance
from vehicle_sim.files import UnreadableFile, read_settings_toml
from vehicle_sim.geodesy import Home
from vehicle_sim.scenario import Faults, Scenario, ScenarioWorld, WindConfig
from vehicle_sim.simulate import Action, ScheduledCommand
from vehicle_sim.world.config import ConfigError, check, from_dict

#: The built-in scenario names, in the order the README reports them.
BUILTIN = ("hover", "loop", "gps-outage", "gps-outage-no-flow", "faults", "agile")
#: Where the built-in scenario files live (the repository's missions/scenarios/).
SCENARIO_DIR = Path(__file__).resolve().parents[2] / "missions" / "scenarios"
#: Wind for a bare mission file: the paper's light breeze.
PATH_WIND = WindConfig(mean_speed_mps=2.0, mean_from_deg=45.0, turbulence="gauss_markov")
#: A bare mission returns and lands after its last item.
PATH_PARAMS = MappingProxyType({"MIS_RTL_AFTER": 1})


@dataclass(frozen=True, slots=True)
class CommandSpec:
    """One scripted operator command, as written in a scenario file (see `ScheduledCommand`)."""

    t_s: float = 0.0
    action: str = "takeoff"
    value: float = math.nan
    retry_until_accepted: bool = False

    def __post_init__(self) -> None:
        names = [a.value for a in Action]
        check(self.action in names, "action", f"must be one of {', '.join(names)}, got {self.action!r}")
        check(self.t_s >= 0.0, "t_s", "must be >= 0")


@dataclass(frozen=True, slots=True)
class ScenarioFile:
    """The typed content of a scenario file (everything but ``[params]``)."""

    name: str = "scenario"
    description: str = ""
    mission: str = ""
    duration_s: float = 120.0
    hover: bool = False
    wind: WindConfig = field(default_factory=WindConfig)
    faults: Faults = field(default_factory=Faults)
    commands: tuple[CommandSpec, ...] = ()
    harness: HarnessDisturbance = field(default_factory=HarnessDisturbance)
    world: ScenarioWorld = field(default_factory=ScenarioWorld)
    realistic_wind: WindConfig | None = None

    def __post_init__(self) -> None:
        check(0.0 < self.duration_s <= 7200.0, "duration_s", "must be in (0, 7200] s")


@dataclass(frozen=True, slots=True)
class EvalScenario:
    """A scenario ready to fly.

    Attributes:
        name: short name (reports and file names).
        description: one line.
        source: the file it came from.
        mission: the mission items (empty: take off and hold).
        home: the site (None: the default, the paper's Nanjing).
        world: wind and faults.
        duration_s: simulated time limit, s.
        params: parameter overrides.
        commands: the operator script (None: the default of `simulate`).
        hover: score the hold against its setpoint (the paper's hover measure).
        harness: harness-side estimator disturbances.
        realistic_wind: the wind on the realistic world profile (None: ``world.wind``).
    """

    name: str
    description: str
    source: str
    mission: tuple[MissionItem, ...]
    home: Home | None
    world: Scenario
    duration_s: float
    params: Mapping[str, float]
    commands: tuple[ScheduledCommand, ...] | None
    hover: bool
    harness: HarnessDisturbance
    realistic_wind: WindConfig | None = None

    @property
    def world_profile(self) -> str:
        """The world profile the scenario flies in."""
        return self.world.world.profile

    def with_profile(self, profile: str | None) -> EvalScenario:
        """The scenario in world profile ``profile`` (None: unchanged), with that profile's wind.

        Raises:
            ConfigError: an unknown profile.
        """
        if profile is None:
            return self
        world = self.world.with_profile(profile)
        if profile == "realistic" and self.realistic_wind is not None:
            world = dataclasses.replace(world, wind=self.realistic_wind)
        return dataclasses.replace(self, world=world)

    @property
    def gps_outages_s(self) -> tuple[tuple[float, float], ...]:
        """The scheduled GPS losses as (start, end), s."""
        return tuple((g.t_start_s, g.t_end_s) for g in self.world.faults.gps_loss)

    @property
    def has_faults(self) -> bool:
        """True when any sensor fault is scheduled."""
        f = self.world.faults
        return bool(f.gps_loss or f.gps_jump or f.mag_disturbance or f.baro_spike or f.flow_dropout)

    def shortened(self, duration_s: float) -> EvalScenario:
        """The same scenario cut to `duration_s` (tests), faults and commands kept as written."""
        return dataclasses.replace(self, duration_s=duration_s)


def load_scenario_file(path: str | Path) -> EvalScenario:
    """Read a scenario ``.toml``.

    Raises:
        ConfigError: naming the file and the bad key (also for a bad mission file or parameter).
    """
    path = Path(path)
    try:
        data = read_settings_toml(path)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except UnreadableFile as exc:
        raise ConfigError(str(exc)) from None
    params = data.pop("params", {})
    if not isinstance(params, dict) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in params.values()
    ):
        raise ConfigError(f"{path}: [params] must map parameter names to numbers")
    try:
        ParamStore(params)
    except ValueError as exc:
        raise ConfigError(f"{path}: [params]: {exc}") from None
    spec = from_dict(ScenarioFile, data, str(path))
    items: tuple[MissionItem, ...] = ()
    home = None
    if spec.mission:
        try:
            mf = read_mission_file(path.parent / spec.mission)
        except MissionFileError as exc:
            raise ConfigError(f"{path}: mission: {exc}") from None
        items, home = mf.items, mf.home
    commands = tuple(
        ScheduledCommand(c.t_s, Action(c.action), c.value, c.retry_until_accepted) for c in spec.commands
    ) or None
    return EvalScenario(
        name=spec.name,
        description=spec.description,
        source=str(path),
        mission=items,
        home=home,
        world=Scenario(spec.name, spec.description, spec.wind, spec.faults),
        duration_s=spec.duration_s,
        params=MappingProxyType(dict(params)),
        commands=commands,
        hover=spec.hover,
        harness=spec.harness,
        realistic_wind=spec.realistic_wind,
    ).with_profile(spec.world.profile)


def mission_duration_s(items: tuple[MissionItem, ...], home: Home | None, cruise_mps: float = 2.0) -> float:
    """A generous time limit for flying a mission: path length at cruise, holds, climb and landing."""
    from vehicle_sim import geodesy

    home = home or Home()
    t = 60.0
    prev = np.zeros(2)
    for it in items:
        if it.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_DELAY) and math.isfinite(it.param1):
            t += max(it.param1, 0.0)
        if it.x != 0 or it.y != 0:
            if it.command in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LAND):
                ne = geodesy.geodetic_to_ned(it.lat_deg, it.lon_deg, home.alt_amsl_m, home)[:2]
                t += 1.5 * float(np.linalg.norm(ne - prev)) / cruise_mps
                prev = ne
        if it.command == MavCmd.DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0:
            cruise_mps = it.param2
    t += 1.5 * float(np.linalg.norm(prev)) / cruise_mps
    return min(t, 3600.0)


def from_mission_file(path: str | Path) -> EvalScenario:
    """A scenario flying a bare ``.plan`` / ``.waypoints`` file in a light breeze, then returning.

    Raises:
        ConfigError: the mission file cannot be read.
    """
    path = Path(path)
    try:
        mf = read_mission_file(path)
    except MissionFileError as exc:
        raise ConfigError(str(exc)) from None
    if not mf.items:
        raise ConfigError(f"{path}: the mission has no items")
    return EvalScenario(
        name=path.stem,
        description=f"mission {path.name} in a 2 m/s breeze",
        source=str(path),
        mission=mf.items,
        home=mf.home,
        world=Scenario(path.stem, "2 m/s NE breeze, Gauss-Markov gusts", PATH_WIND, Faults()),
        duration_s=mission_duration_s(mf.items, mf.home),
        params=PATH_PARAMS,
        commands=None,
        hover=any(it.command == MavCmd.NAV_LOITER_TIME for it in mf.items),
        harness=HarnessDisturbance(),
    )


def resolve(name_or_path: str) -> EvalScenario:
    """A built-in scenario name, a scenario ``.toml``, or a ``.plan`` / ``.waypoints`` path.

    Raises:
        ConfigError: unknown name, missing or bad file (the message says which).
    """
    if name_or_path in BUILTIN:
        path = SCENARIO_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            raise ConfigError(f"built-in scenario {name_or_path!r}: {path} not found (run from a source checkout)")
        return load_scenario_file(path)
    path = Path(name_or_path)
    if path.suffix in (".plan", ".waypoints"):
        return from_mission_file(path)
    if path.suffix == ".toml":
        return load_scenario_file(path)
    raise ConfigError(
        f"unknown scenario {name_or_path!r}: use one of {', '.join(BUILTIN)}, "
        "or a path to a .plan, .waypoints or scenario .toml file"
    )
