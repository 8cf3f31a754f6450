"""A campaign file and the flights it samples: run i is a pure function of the file and i.

A campaign file (``missions/campaigns/*.toml``) names the eval scenario it
starts from, the estimators to pair on each flight, and the distribution of
each sampled parameter (`PARAMETERS`)::

    name = "loop"
    description = "the paper's waypoint loop under varied wind and sensors"
    scenario = "loop"          # an eval scenario name, or a path relative to this file
    duration_s = 160.0         # optional: cut the scenario's flight
    seed = 2013                # the campaign seed
    runs = 200                 # default number of runs (--runs overrides)
    estimators = ["srcdkf", "ekf"]
    [sample]
    wind_speed_mps = { uniform = [0.0, 5.0] }
    imu_noise_scale = { loguniform = [0.5, 2.0] }
    gps_latency_s = 0.12       # a bare number is a constant

Run i draws its world seed from ``SeedSequence(seed, spawn_key=(i,))`` (the
i-th child of ``SeedSequence(seed).spawn``) and each parameter from its own
child ``spawn_key=(i, crc32(name))``, so a run does not depend on how many
runs there are, on which worker flies it, or on which other parameters the
file samples.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle_sim.evaluation import runner, scenarios
from vehicle_sim.evaluation.scenarios import EvalScenario
from vehicle_sim.files import MAX_SETTINGS_BYTES, UnreadableFile, check_structure, read_text
from vehicle_sim.scenario import GpsJump, GpsLoss, GustEvent, MagDisturbance
from vehicle_sim.world.config import ConfigError
from vehicle_sim.world.world import WorldConfig

#: Where the shipped campaign files live (the repository's missions/campaigns/).
CAMPAIGN_DIR = Path(__file__).resolve().parents[2] / "missions" / "campaigns"
#: Most runs one campaign may ask for (a guard against a mistyped count).
MAX_RUNS = 100_000
#: The distributions a ``[sample]`` entry may use, with their argument count.
DISTRIBUTIONS: dict[str, int] = {"uniform": 2, "loguniform": 2, "normal": 2, "choice": -1}


def _scaled(obj: object, factor: float, *names: str) -> object:
    return dataclasses.replace(obj, **{n: getattr(obj, n) * factor for n in names})


def _wind(s: EvalScenario, **changes: object) -> EvalScenario:
    world = s.world
    return dataclasses.replace(s, world=dataclasses.replace(world, wind=dataclasses.replace(world.wind, **changes)))


def _add_fault(s: EvalScenario, kind: str, fault: object) -> EvalScenario:
    faults = s.world.faults
    new = dataclasses.replace(faults, **{kind: (*getattr(faults, kind), fault)})
    return dataclasses.replace(s, world=dataclasses.replace(s.world, faults=new))


@dataclass(frozen=True, slots=True)
class Parameter:
    """One sampled parameter: what it means and how it changes a flight.

    Attributes:
        description: one line for ``--help`` and the README.
        scenario: (scenario, value, all sampled values) -> the changed scenario, or None.
        world: (world config, value) -> the changed config, or None.
    """

    description: str
    scenario: Callable[[EvalScenario, float, Mapping[str, float]], EvalScenario] | None = None
    world: Callable[[WorldConfig, float], WorldConfig] | None = None


def _gust(s: EvalScenario, v: float, p: Mapping[str, float]) -> EvalScenario:
    if v <= 0.0:
        return s
    gust = GustEvent(t_start_s=p.get("gust_t_s", 30.0), duration_s=2.0, amplitude_mps=v,
                     from_deg=p.get("gust_from_deg", s.world.wind.mean_from_deg))
    return _wind(s, gusts=(*s.world.wind.gusts, gust))


def _gps_loss(s: EvalScenario, v: float, p: Mapping[str, float]) -> EvalScenario:
    if v <= 0.0:
        return s
    start = p.get("gps_loss_start_s", 60.0)
    return _add_fault(s, "gps_loss", GpsLoss(t_start_s=start, t_end_s=start + v))


def _gps_jump(s: EvalScenario, v: float, p: Mapping[str, float]) -> EvalScenario:
    if v <= 0.0:
        return s
    return _add_fault(s, "gps_jump", GpsJump(t_s=p.get("gps_jump_t_s", 60.0), duration_s=5.0, offset_m=v,
                                             bearing_deg=p.get("gps_jump_bearing_deg", 90.0)))


def _mag_disturbance(s: EvalScenario, v: float, p: Mapping[str, float]) -> EvalScenario:
    if v <= 0.0:
        return s
    start = p.get("mag_disturbance_start_s", 60.0)
    return _add_fault(s, "mag_disturbance", MagDisturbance(t_start_s=start, t_end_s=start + p.get("mag_disturbance_s", 20.0),
                                                           axis="x", magnitude_gauss=v))


def _turbulence(s: EvalScenario, v: float, _: Mapping[str, float]) -> EvalScenario:
    w = s.world.wind
    return _wind(s, gm_sigma_horizontal_mps=w.gm_sigma_horizontal_mps * v, gm_sigma_vertical_mps=w.gm_sigma_vertical_mps * v,
                 dryden_w20_mps=w.dryden_w20_mps * v)


def _yaw_error(s: EvalScenario, v: float, _: Mapping[str, float]) -> EvalScenario:
    return dataclasses.replace(s, harness=dataclasses.replace(s.harness, initial_yaw_error_deg=v))


#: Every parameter a ``[sample]`` table may set. Times are on the flight computer's clock.
#: Scales multiply the scenario's (or the default sensor model's) value; the filter's own
#: noise model (the CDKF_* parameters) is left alone, so a scale above 1 is a mis-modelled sensor.
PARAMETERS: dict[str, Parameter] = {
    "wind_speed_mps": Parameter("mean wind speed, m/s", lambda s, v, _: _wind(s, mean_speed_mps=v)),
    "wind_from_deg": Parameter("mean wind direction (blowing from), deg", lambda s, v, _: _wind(s, mean_from_deg=v % 360.0)),
    "turbulence_scale": Parameter("turbulence intensity (Gauss-Markov sigmas, Dryden W20) x", _turbulence),
    "gust_amplitude_mps": Parameter("an extra 2 s 1-cos gust of this amplitude (0: none), m/s", _gust),
    "gust_t_s": Parameter("when that gust starts (default 30), s"),
    "gust_from_deg": Parameter("where that gust blows from (default the mean wind's), deg"),
    "imu_noise_scale": Parameter("gyro and accelerometer white noise x", world=lambda c, v: dataclasses.replace(
        c, imu=_scaled(c.imu, v, "gyro_noise_density_rad_s_sqrt_hz", "accel_noise_density_mps2_sqrt_hz"))),
    "imu_bias_scale": Parameter("gyro and accelerometer bias (turn-on, Gauss-Markov, random walk) x",
                                world=lambda c, v: dataclasses.replace(c, imu=_scaled(
                                    c.imu, v, "gyro_bias_turn_on_std_rad_s", "gyro_bias_gm_std_rad_s",
                                    "gyro_bias_rw_rad_s2_sqrt_hz", "accel_bias_turn_on_std_mps2",
                                    "accel_bias_gm_std_mps2", "accel_bias_rw_mps3_sqrt_hz"))),
    "gps_bias_scale": Parameter("GPS slowly varying position bias x", world=lambda c, v: dataclasses.replace(
        c, gps=_scaled(c.gps, v, "pos_bias_std_horizontal_m", "pos_bias_std_vertical_m"))),
    "gps_latency_s": Parameter("GPS fix latency, s", world=lambda c, v: dataclasses.replace(
        c, gps=dataclasses.replace(c.gps, latency_s=v))),
    "mag_interference_scale": Parameter("magnetometer hard/soft iron and motor-current interference x",
                                        world=lambda c, v: dataclasses.replace(c, mag=_scaled(
                                            c.mag, v, "hard_iron_std_gauss", "soft_iron_diag_std",
                                            "soft_iron_offdiag_std", "current_coeff_gauss_per_a"))),
    "initial_yaw_error_deg": Parameter("heading error written into the filter at alignment, deg", _yaw_error),
    "gps_loss_s": Parameter("a GPS outage of this length (0: none), s", _gps_loss),
    "gps_loss_start_s": Parameter("when that outage starts (default 60), s"),
    "gps_jump_m": Parameter("a 5 s GPS position jump of this size (0: none), m", _gps_jump),
    "gps_jump_t_s": Parameter("when that jump starts (default 60), s"),
    "gps_jump_bearing_deg": Parameter("the jump's direction (default 90, east), deg"),
    "mag_disturbance_gauss": Parameter("a body-x magnetic disturbance of this size (0: none), G", _mag_disturbance),
    "mag_disturbance_start_s": Parameter("when that disturbance starts (default 60), s"),
    "mag_disturbance_s": Parameter("how long it lasts (default 20), s"),
}


@dataclass(frozen=True, slots=True)
class Distribution:
    """How one parameter is drawn: ``constant`` (args: the value), ``uniform`` / ``loguniform``
    (low, high), ``normal`` (mean, std) or ``choice`` (the values, equally likely)."""

    kind: str
    args: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        """One value from `rng`."""
        a = self.args
        if self.kind == "constant":
            return a[0]
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        return a[int(rng.integers(len(a)))]


def _distribution(where: str, value: object) -> Distribution:
    """Parse one ``[sample]`` entry (see `Distribution`).

    Raises:
        ConfigError: naming `where` and what is wrong.
    """
    def number(v: object) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if number(value):
        return Distribution("constant", (float(value),))
    if not isinstance(value, dict) or len(value) != 1:
        raise ConfigError(f"{where}: must be a number or one of {{ {' | '.join(DISTRIBUTIONS)} = [...] }}")
    (kind, args), = value.items()
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}: unknown distribution {kind!r} (use one of {', '.join(DISTRIBUTIONS)})")
    want = DISTRIBUTIONS[kind]
    if not isinstance(args, list) or not args or not all(number(v) for v in args) or (want > 0 and len(args) != want):
        count = "one or more numbers" if want < 0 else f"{want} numbers"
        raise ConfigError(f"{where}: {kind} takes a list of {count}, got {args!r}")
    args_f = tuple(float(v) for v in args)
    if kind in ("uniform", "loguniform") and not args_f[0] < args_f[1]:
        raise ConfigError(f"{where}: {kind} needs low < high, got {list(args_f)}")
    if kind == "loguniform" and args_f[0] <= 0.0:
        raise ConfigError(f"{where}: loguniform needs low > 0, got {args_f[0]}")
    if kind == "normal" and args_f[1] < 0.0:
        raise ConfigError(f"{where}: normal needs std >= 0, got {args_f[1]}")
    return Distribution(kind, args_f)


@dataclass(frozen=True, slots=True)
class Campaign:
    """A loaded campaign file.

    Attributes:
        name, description: for reports and file names.
        source: the file it came from.
        digest: SHA-256 of the file's bytes (results of another file are refused on --resume).
        scenario: the eval scenario every run starts from (params as a plain dict, so it pickles).
        seed: the campaign seed.
        runs: the default number of runs.
        estimators: (estimator, attitude mode) pairs flown on each run, on the same seed.
        sample: parameter name -> distribution, in file order.
    """

    name: str
    description: str
    source: str
    digest: str
    scenario: EvalScenario
    seed: int
    runs: int
    estimators: tuple[tuple[str, str], ...]
    sample: Mapping[str, Distribution]

    def run_spec(self, i: int) -> RunSpec:
        """Run `i`: its world seed, sampled parameters, scenario and sensor models.

        Raises:
            ConfigError: a sampled value the scenario or sensor models refuse (names the run and parameter).
        """
        world_seed = int(np.random.SeedSequence(self.seed, spawn_key=(i,)).generate_state(1)[0])
        values = {name: dist.draw(np.random.default_rng(np.random.SeedSequence(
            self.seed, spawn_key=(i, zlib.crc32(name.encode()))))) for name, dist in self.sample.items()}
        scenario, world = self.scenario, WorldConfig()
        for name, value in values.items():
            p = PARAMETERS[name]
            try:
                if p.scenario:
                    scenario = p.scenario(scenario, value, values)
                if p.world:
                    world = p.world(world, value)
            except ConfigError as exc:
                raise ConfigError(f"{self.source}: run {i}: {name} = {value:g}: {exc}") from None
        return RunSpec(i, world_seed, tuple(values.items()), scenario, world, self.estimators)


@dataclass(frozen=True, slots=True)
class RunSpec:
    """Everything one run needs, picklable (what the driver sends a worker).

    Attributes:
        run: its index in the campaign.
        seed: the world seed (every estimator of the run flies it: the same sensor streams).
        params: the sampled (name, value) pairs.
        scenario: the scenario with the sampled wind, faults and harness disturbance.
        world_config: the sensor models with the sampled error scales.
        estimators: (estimator, attitude mode) pairs.
    """

    run: int
    seed: int
    params: tuple[tuple[str, float], ...]
    scenario: EvalScenario
    world_config: WorldConfig
    estimators: tuple[tuple[str, str], ...]


def _estimators(where: str, names: object, attitude: str) -> tuple[tuple[str, str], ...]:
    if not isinstance(names, list) or not names or len(set(map(str, names))) != len(names):
        raise ConfigError(f"{where}: estimators must be a non-empty list of distinct names from {runner.ESTIMATORS}")
    out = []
    for name in names:
        mode = attitude if name == "srcdkf" else "error15"
        try:
            runner.check_choice(str(name), mode)
        except ValueError as exc:
            raise ConfigError(f"{where}: estimators: {exc}") from None
        out.append((str(name), mode))
    return tuple(out)


_KEYS = {"name", "description", "scenario", "duration_s", "seed", "runs", "estimators", "attitude", "sample"}


def load(path_or_name: str | Path) -> Campaign:
    """Read a campaign file, or a shipped one by name (``"smoke"`` is ``missions/campaigns/smoke.toml``).

    Raises:
        ConfigError: naming the file and the bad key (also for a bad scenario it names).
    """
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = CAMPAIGN_DIR / f"{path_or_name}.toml"
        if not path.is_file():
            shipped = ", ".join(sorted(p.stem for p in CAMPAIGN_DIR.glob("*.toml")))
            raise ConfigError(f"no campaign file {path_or_name!r} and no shipped campaign of that name "
                              f"(shipped: {shipped or 'none, run from a source checkout'})")
    try:
        text = read_text(path, MAX_SETTINGS_BYTES)
        check_structure(text, str(path), "toml")
        data = tomllib.loads(text)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except UnreadableFile as exc:
        raise ConfigError(str(exc)) from None
    where = str(path)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_KEYS))})")
    ref = data.get("scenario")
    if not isinstance(ref, str) or not ref:
        raise ConfigError(f"{where}: scenario must name an eval scenario (e.g. \"loop\") or a file")
    scenario = scenarios.resolve(ref if ref in scenarios.BUILTIN else str(path.parent / ref))
    duration = data.get("duration_s")
    if duration is not None:
        if not isinstance(duration, (int, float)) or not 0.0 < duration <= 7200.0:
            raise ConfigError(f"{where}: duration_s must be in (0, 7200] s, got {duration!r}")
        scenario = scenario.shortened(float(duration))
    scenario = dataclasses.replace(scenario, params=dict(scenario.params))
    seed, runs = data.get("seed", 0), data.get("runs", 10)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigError(f"{where}: seed must be an integer >= 0, got {seed!r}")
    if not isinstance(runs, int) or isinstance(runs, bool) or not 1 <= runs <= MAX_RUNS:
        raise ConfigError(f"{where}: runs must be an integer in [1, {MAX_RUNS}], got {runs!r}")
    sample = data.get("sample", {})
    if not isinstance(sample, dict):
        raise ConfigError(f"{where}: [sample] must be a table of parameter = distribution")
    for name in sample:
        if name not in PARAMETERS:
            raise ConfigError(f"{where}: [sample]: unknown parameter {name!r} (known: {', '.join(PARAMETERS)})")
    campaign = Campaign(
        name=str(data.get("name", path.stem)),
        description=str(data.get("description", "")),
        source=where,
        digest=hashlib.sha256(text.encode()).hexdigest(),
        scenario=scenario,
        seed=seed,
        runs=runs,
        estimators=_estimators(where, data.get("estimators", ["srcdkf", "ekf"]), str(data.get("attitude", "error15"))),
        sample={name: _distribution(f"{where}: [sample] {name}", v) for name, v in sample.items()},
    )
    campaign.run_spec(0)  # a sampled value the models refuse is reported now, not on a worker
    return campaign
