"""The World: quadrotor physics, wind and sensors behind one small API.

Contract (stable; the flight computer's simulation loop and the tests rely on it)::

    world = World(config=None, seed=0, scenario=None, home=None, initial=None)

(no config: the sensor models of the scenario's world profile, `WorldConfig.for_profile`)
    samples = world.advance(t_end_s, motor_cmd_rad_s)

- ``advance`` runs the physics at ``config.physics_rate_hz`` (1 kHz) with the
  four rotor-speed commands (rad/s, PX4 motor order, clipped to [0, omega_max])
  held until ``t_end_s`` (rounded to the physics grid), and returns every sensor
  sample (`vehicle_sim.samples`) that became available in (t, t_end], in arrival
  order (ties: IMU, mag, baro, flow, range, power module; GPS by its arrival
  time). The closed loop calls it every 4 ms (250 Hz).
- ``world.t_s``: simulated time, s (the flight computer's clock: 0 at boot).
- ``world.truth``: a frozen `TruthState` snapshot (for evaluation, tests and the
  truth-fed scripted flyer only; the flight computer never reads it).
- ``world.home`` (`vehicle_sim.geodesy.Home`), ``world.magnetic_field``
  (declination / inclination / intensity / NED vector at home),
  ``world.config`` (`WorldConfig`; ``world.airframe`` is ``config.airframe``,
  the constants a controller needs: mass, arm length, k_T, kappa, omega_max,
  inertia) and ``world.scenario``.

Frames and units: NED about home (the CG's position on the ground at start),
body FRD, quaternion body -> NED scalar first, SI units, gauss. Every random
draw comes from ``seed`` through `numpy.random.SeedSequence.spawn`, one
generator per component, so a run is reproducible and one sensor's settings do
not change another's noise. GPS samples carry geodetic lat/lon/alt (through
`vehicle_sim.geodesy`) and their measurement epoch in ``t_pps_s``.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.geodesy import Home, MagneticField
from vehicle_sim.samples import (
    BaroSample,
    BatterySample,
    FlowSample,
    GpsSample,
    ImuSample,
    MagSample,
    RangeSample,
    Sample,
)
from vehicle_sim.scenario import Scenario, check_world_profile
from vehicle_sim.world import battery, dynamics, engine, wind
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.battery import BatteryConfig
from vehicle_sim.world.config import ConfigError, check, load_toml
from vehicle_sim.world.sensors import baro, flow, gps, imu, mag, power, rangefinder
from vehicle_sim.world.sensors.baro import BaroConfig
from vehicle_sim.world.sensors.flow import FlowConfig
from vehicle_sim.world.sensors.gps import GpsConfig
from vehicle_sim.world.sensors.imu import ImuConfig
from vehicle_sim.world.sensors.mag import MagConfig
from vehicle_sim.world.sensors.power import PowerModuleConfig
from vehicle_sim.world.sensors.rangefinder import RangeFinderConfig

#: Where the world profiles' sensor overrides live (`WorldConfig.for_profile`).
PROFILE_DIR = Path(__file__).parent / "profiles"
#: Length of each noise block, normals per stream.
NOISE_BLOCK = 1 << 15
#: Physics steps per kernel call at most (bounds the rows a call writes).
MAX_STEPS_PER_CALL = 1000
#: Sample-row arenas hold this many calls' rows at most (see `World._new_arena`).
ARENA_CALLS = 2
#: Reported accuracy (m, m/s) and satellites while the receiver has no fix.
NO_FIX_ACCURACY = 99.99
NO_FIX_SATELLITES = 3


@dataclass(frozen=True, slots=True)
class WorldConfig:
    """Everything about the vehicle and its sensors (the scenario holds wind and faults).

    Attributes:
        physics_rate_hz: RK4 rate; every sensor rate must divide it.
        airframe: the airframe constants.
        imu, mag, gps, baro, flow, range_finder: sensor models.
        battery: the battery pack.
        power: the power module measuring it (BatterySample).
    """

    physics_rate_hz: float = 1000.0
    airframe: Airframe = field(default_factory=Airframe)
    imu: ImuConfig = field(default_factory=ImuConfig)
    mag: MagConfig = field(default_factory=MagConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    baro: BaroConfig = field(default_factory=BaroConfig)
    flow: FlowConfig = field(default_factory=FlowConfig)
    range_finder: RangeFinderConfig = field(default_factory=RangeFinderConfig)
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    power: PowerModuleConfig = field(default_factory=PowerModuleConfig)

    def __post_init__(self) -> None:
        check(self.physics_rate_hz >= 100.0, "physics_rate_hz", f"must be >= 100, got {self.physics_rate_hz}")
        check(
            not self.imu.dlpf or self.imu.internal_rate_hz == self.physics_rate_hz,
            "imu.internal_rate_hz",
            f"the DLPF runs at the physics rate {self.physics_rate_hz} Hz, got {self.imu.internal_rate_hz}",
        )
        for name in ("imu", "mag", "gps", "baro", "flow", "range_finder", "power"):
            rate = getattr(self, name).rate_hz
            ratio = self.physics_rate_hz / rate
            check(
                abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
                f"{name}.rate_hz",
                f"{rate} Hz does not divide the physics rate {self.physics_rate_hz} Hz",
            )

    @classmethod
    def from_toml(cls, path: str | Path) -> WorldConfig:
        """Load from a TOML file with tables [airframe], [imu], [mag], [gps], [baro], [flow], [power], ...

        Raises:
            ConfigError: naming the file and the bad or unknown key.
        """
        return load_toml(cls, path)

    @classmethod
    def for_profile(cls, profile: str) -> WorldConfig:
        """The sensor models of a world profile: "paper" is the defaults, "realistic" the
        overrides in ``vehicle_sim/world/profiles/realistic.toml``.

        Raises:
            ConfigError: an unknown profile (the message lists the known ones).
        """
        if check_world_profile(profile) == "paper":
            return cls()
        return load_toml(cls, PROFILE_DIR / f"{profile}.toml")

    def period_steps(self, rate_hz: float) -> int:
        """Physics steps per sample at ``rate_hz``."""
        return int(round(self.physics_rate_hz / rate_hz))


@dataclass(frozen=True, slots=True)
class InitialState:
    """Where the vehicle starts (default: at rest on the ground at home, facing north).

    A start with pos_ned_m[2] >= 0 and no upward velocity is on the ground.
    """

    pos_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    vel_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    q_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    omega_body_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_rad_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check(math.sqrt(sum(c * c for c in self.q_wxyz)) > 0.5, "q_wxyz", "must be a (near-)unit quaternion")
        check(self.pos_ned_m[2] <= 0.0, "pos_ned_m", "the CG cannot start below the ground (down > 0)")


@dataclass(frozen=True, slots=True)
class TruthState:
    """The true state at one instant (never seen by the flight computer).

    Attributes:
        t_s: time, s.
        pos_ned_m, vel_ned_mps, accel_ned_mps2: CG kinematics, NED, (3,).
        q_wxyz: attitude body -> NED, scalar first, (4,).
        omega_body_rad_s: body rate, FRD, (3,).
        specific_force_body_mps2: accelerometer truth, FRD, (3,).
        rotor_rad_s: rotor speeds, PX4 order, (4,).
        on_ground: resting on the ground.
        height_agl_m: CG height above the ground, m.
        wind_ned_mps: wind at the vehicle, NED, (3,).
        gyro_bias_rad_s, accel_bias_mps2: the IMU's current additive bias, FRD, (3,).
        imu_temperature_c: IMU temperature, deg C.
        mag_bias_body_gauss: hard iron + residual + motor-current field, FRD, gauss (3,).
        baro_bias_m: baro datum offset + drift, m.
        gps_bias_ned_m: GPS Gauss-Markov position bias, NED, m (3,).
        battery_voltage_v, battery_current_a, battery_remaining: pack state (remaining 0-1).
    """

    t_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    accel_ned_mps2: np.ndarray
    q_wxyz: np.ndarray
    omega_body_rad_s: np.ndarray
    specific_force_body_mps2: np.ndarray
    rotor_rad_s: np.ndarray
    on_ground: bool
    height_agl_m: float
    wind_ned_mps: np.ndarray
    gyro_bias_rad_s: np.ndarray
    accel_bias_mps2: np.ndarray
    imu_temperature_c: float
    mag_bias_body_gauss: np.ndarray
    baro_bias_m: float
    gps_bias_ned_m: np.ndarray
    battery_voltage_v: float
    battery_current_a: float
    battery_remaining: float


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _fault_tables(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    f = scenario.faults
    mag_events = np.zeros((len(f.mag_disturbance), 5))
    for i, d in enumerate(f.mag_disturbance):
        mag_events[i, :2] = d.t_start_s, d.t_end_s
        mag_events[i, 2 + "xyz".index(d.axis)] = d.magnitude_gauss
    mag_places = np.array(
        [[a.north_m, a.east_m, a.down_m, a.radius_m, *a.field_ned_gauss] for a in f.mag_anomaly]
    ).reshape(-1, 7)
    baro_events = np.array([[s.t_s, s.t_s + s.duration_s, s.magnitude_m] for s in f.baro_spike]).reshape(-1, 3)
    flow_events = np.array([[d.t_start_s, d.t_end_s] for d in f.flow_dropout]).reshape(-1, 2)
    return mag_events, baro_events, flow_events, mag_places


class World:
    """The simulated quadrotor world; see the module docstring for the contract."""

    def __init__(
        self,
        config: WorldConfig | None = None,
        seed: int = 0,
        scenario: Scenario | None = None,
        home: Home | None = None,
        initial: InitialState | None = None,
    ) -> None:
        self.scenario = scenario if scenario is not None else Scenario()
        self.config = config if config is not None else WorldConfig.for_profile(self.scenario.world.profile)
        self.home = home if home is not None else Home()
        self.magnetic_field: MagneticField = geodesy.home_magnetic_field(self.home)
        self.seed = seed
        cfg = self.config
        af = cfg.airframe
        self._dt_s = 1.0 / cfg.physics_rate_hz
        # New components go at the end: SeedSequence children are numbered, so the
        # existing ones keep their noise.
        names = ("wind", "imu", "mag", "baro", "flow", "range", "gps", "gps_delivery", "power", "gps_sky")
        self._rngs = dict(
            zip(names, (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(names))))
        )
        streams = ("wind", "imu", "mag", "baro", "flow", "range", "gps", "power")  # engine.STREAM_* order
        assert len(streams) == engine.N_STREAMS
        self._stream_rngs = [self._rngs[n] for n in streams]

        # All float state in one vector, all constants in another (engine.STATE_LAYOUT,
        # engine.PARAM_LAYOUT); the attributes below are named views into them.
        self._st = np.zeros(engine.N_STATE)
        self._par = np.zeros(engine.N_PARAM)
        self._ist = np.zeros(engine.N_ISTATE, dtype=np.int64)
        view = {name: self._st[a:b] for name, (a, b) in engine.STATE_LAYOUT.items()}
        pview = {name: self._par[a:b] for name, (a, b) in engine.PARAM_LAYOUT.items()}

        # Physics.
        init = initial if initial is not None else InitialState()
        self._x = view["x"]
        self._x[dynamics.POS] = init.pos_ned_m
        self._x[dynamics.VEL] = init.vel_ned_mps
        q = np.asarray(init.q_wxyz, float)
        self._x[dynamics.QUAT] = q / np.linalg.norm(q)
        self._x[dynamics.OMEGA] = init.omega_body_rad_s
        self._x[dynamics.ROTOR] = init.rotor_rad_s
        self._force = view["force"]
        self._wind_now = view["wind_now"]
        pview["dyn"][:] = dynamics.airframe_params(af)
        self._par[engine.P_CG_HEIGHT] = af.cg_height_m
        self._par[engine.P_HOME_ALT] = self.home.alt_amsl_m
        self._par[engine.P_DT] = self._dt_s
        on_ground = init.pos_ned_m[2] >= 0.0 and init.vel_ned_mps[2] >= 0.0
        self._ist[engine.I_ON_GROUND] = 1 if on_ground else 0
        self._cmd = np.zeros(4)

        # Wind.
        wcfg = self.scenario.wind
        turb = wind.turbulence_filter(wcfg, self._dt_s)
        n_w = turb.a.shape[0]
        assert n_w <= engine.MAX_WIND_STATES, "a turbulence model with more states than the state vector holds"
        self._ist[engine.I_N_WIND] = n_w
        if n_w:
            chol = np.linalg.cholesky(turb.p0 + 1e-18 * np.eye(n_w))
            view["wind"][:n_w] = chol @ self._rngs["wind"].standard_normal(n_w)
        pview["wind_mean"][:] = wcfg.mean_ned_mps
        self._wind_now[:] = wcfg.mean_ned_mps + turb.c @ view["wind"][:n_w]
        if on_ground:
            self._force[:] = dynamics.ned_to_body(self._x[dynamics.QUAT], 0.0, 0.0, -af.gravity_mps2)
        else:
            self._force[:] = dynamics.specific_force_body(self._x, self._wind_now, pview["dyn"])

        # Sensors and battery.
        self._periods = self._ist[engine.I_PERIODS : engine.I_PERIODS + engine.N_SENSORS]
        self._periods[:] = [
            cfg.period_steps(cfg.imu.rate_hz),
            cfg.period_steps(cfg.mag.rate_hz),
            cfg.period_steps(cfg.baro.rate_hz),
            cfg.period_steps(cfg.flow.rate_hz),
            cfg.period_steps(cfg.range_finder.rate_hz),
            cfg.period_steps(cfg.gps.rate_hz),
            cfg.period_steps(cfg.power.rate_hz),
        ]
        view["imu"][:] = imu.imu_init_state(cfg.imu, self._rngs["imu"])
        pview["imu"][:] = imu.imu_params(cfg.imu)
        if cfg.imu.dlpf:
            imu.dlpf_settle(view["imu_vib"], pview["imu"], self._x[dynamics.OMEGA], self._force)
        view["mag"][:] = mag.mag_init_state(cfg.mag, self._rngs["mag"])
        pview["mag"][:] = mag.mag_params(cfg.mag)
        pview["field_ned"][:] = self.magnetic_field.field_ned_gauss
        view["baro"][:] = baro.baro_init_state(cfg.baro, self._rngs["baro"])
        pview["baro"][:] = baro.baro_params(cfg.baro)
        self._par[engine.P_BARO_AIRFRAME] = 1.0 if cfg.baro.airframe_errors else 0.0
        view["flow"][:] = flow.flow_init_state(cfg.flow, self._rngs["flow"])
        pview["flow"][:] = flow.flow_params(cfg.flow)
        flow.flow_reset(view["flow_acc"])
        pview["range"][:] = rangefinder.range_params(cfg.range_finder)
        view["gps"][:] = gps.gps_init_state(cfg.gps, self._rngs["gps"])
        pview["gps"][:] = gps.gps_params(cfg.gps)
        view["battery"][:] = battery.battery_init_state(cfg.battery)
        pview["battery"][:] = battery.battery_params(cfg.battery, af.yaw_moment_ratio_m, af.thrust_coeff_n_per_rad2_s2)
        view["power"][:] = power.power_init_state(cfg.battery)
        pview["power"][:] = power.power_params(cfg.power, cfg.battery)
        mag_events, baro_events, flow_events, mag_places = _fault_tables(self.scenario)
        self._gps_pending: deque[_PendingFix] = deque()
        self._sky = _Sky(cfg.gps, self._rngs["gps_sky"]) if _Sky.wanted(cfg.gps) else None
        self._last_fix: tuple[float, float, float] = (self.home.lat_deg, self.home.lon_deg, self.home.alt_amsl_m)
        # Load pymap3d and derive the home's geodetic frame now rather than at the first fix.
        geodesy.ned_to_geodetic(np.zeros((1, 3)), self.home)

        self._noise = np.empty((engine.N_STREAMS, NOISE_BLOCK))
        self._cursors = self._ist[engine.I_CURSORS : engine.I_CURSORS + engine.N_STREAMS]
        for s in range(engine.N_STREAMS):
            self._refill(s)
        # The most rows one kernel call can write.
        self._max_rows = engine.N_SENSORS * (MAX_STEPS_PER_CALL // int(self._periods.min()) + 1)
        self._imu_dt_s = float(self._periods[engine.KIND_IMU] * self._dt_s)
        self._rate_hz = float(cfg.physics_rate_hz)
        self._cg_height_m = af.cg_height_m
        self._flow_has_gyro = cfg.flow.has_gyro
        self._range_limits = (cfg.range_finder.min_distance_m, cfg.range_finder.max_distance_m)
        self._baro_temp_c = cfg.baro.temperature_c
        self._tables = engine.pack_tables(
            [turb.a, turb.l, turb.c, wind.gust_table(wcfg), mag_events, baro_events, flow_events, mag_places],
            self._ist,
        )
        self._new_arena()

    # -- public API ---------------------------------------------------------

    @property
    def t_s(self) -> float:
        """Simulated time, s."""
        return self._ist.item(engine.I_STEP) * self._dt_s

    @property
    def airframe(self) -> Airframe:
        """The airframe constants (``config.airframe``)."""
        return self.config.airframe

    def advance(self, t_end_s: float, motor_cmd_rad_s) -> list[Sample]:
        """Run the world to t_end_s with the rotor-speed command held (zero-order hold).

        Args:
            t_end_s: end time, s (rounded to the physics step); not before `t_s`.
            motor_cmd_rad_s: four rotor-speed commands, rad/s, PX4 motor order;
                clipped to [0, omega_max]; a non-finite command is an error.

        Returns:
            The sensor samples that became available in (t_s, t_end_s], in arrival order.

        Raises:
            ValueError: on a command of the wrong shape or non-finite, or t_end_s < t_s.
        """
        self._cmd[:] = motor_cmd_rad_s
        ist = self._ist
        step = ist.item(engine.I_STEP)  # item(): a Python int, at half the cost of int(ist[i])
        n_steps = int(round(t_end_s * self._rate_hz)) - step
        if n_steps < 0:
            raise ValueError(f"t_end_s={t_end_s} is before the world time {self.t_s}")
        samples: list[Sample] = []
        while n_steps > 0:
            engine.run(min(n_steps, MAX_STEPS_PER_CALL), *self._args)
            if ist[engine.I_BAD_CMD]:
                raise ValueError(f"motor command must be finite, got {motor_cmd_rad_s!r}")
            rows = ist.item(engine.I_ROWS)
            if rows:
                self._rows_to_samples(self._row0, rows, samples)
                self._row0 += rows
                if self._row0 > self._last_row0:
                    self._new_arena()
            done = ist.item(engine.I_STEPS_DONE)
            step += done
            n_steps -= done
            if n_steps and done < MAX_STEPS_PER_CALL:
                # The kernel stopped at a step where some stream could not cover one more
                # step: refill exactly those, so refills do not depend on how calls are chunked.
                for s in range(engine.N_STREAMS):
                    if self._cursors[s] + engine.MAX_NOISE_PER_STEP > NOISE_BLOCK:
                        self._refill(s)
        pending = self._gps_pending
        if pending and pending[0].arrival_s <= step * self._dt_s:
            self._deliver_gps(step * self._dt_s, samples)
        return samples

    @property
    def truth(self) -> TruthState:
        """A snapshot of the true state now (read-only arrays)."""
        snap = self._st.copy()
        snap.setflags(write=False)
        extras = np.empty(engine.N_TRUTH)
        engine.truth_extras(self._st, self._par, self._ist, extras)
        extras.setflags(write=False)
        x0, f0, w0, gps0, bat0 = engine.X0, engine.F0, engine.WN0, engine.GPS0, engine.BAT0
        t_s = int(self._ist[engine.I_STEP]) * self._dt_s
        return TruthState(
            t_s,
            snap[x0 : x0 + 3],
            snap[x0 + 3 : x0 + 6],
            extras[engine.TRUTH_ACCEL],
            snap[x0 + 6 : x0 + 10],
            snap[x0 + 10 : x0 + 13],
            snap[f0 : f0 + 3],
            snap[x0 + 13 : x0 + 17],
            bool(self._ist[engine.I_ON_GROUND]),
            self._cg_height_m - float(snap[x0 + 2]),
            snap[w0 : w0 + 3],
            extras[engine.TRUTH_GYRO_BIAS],
            extras[engine.TRUTH_ACCEL_BIAS],
            float(extras[engine.TRUTH_TEMP]),
            extras[engine.TRUTH_MAG_BIAS],
            float(extras[engine.TRUTH_BARO_BIAS]),
            snap[gps0 : gps0 + 3],
            float(snap[bat0 + battery.S_VOLTAGE]),
            float(snap[bat0 + battery.S_CURRENT]),
            max(float(snap[bat0 + battery.S_SOC]), 0.0),  # the reserve below 0 is not "remaining"
        )

    # -- internals ----------------------------------------------------------

    def _refill(self, stream: int) -> None:
        self._noise[stream] = self._stream_rngs[stream].standard_normal(NOISE_BLOCK)
        self._cursors[stream] = 0

    def _new_arena(self) -> None:
        """Give the kernel fresh rows to write samples to.

        Samples are read-only views of the rows, with no copy, so rows are never
        written twice: when the arena has no room for one more call's rows, the
        kernel moves on to a new one (the old one lives while samples view it).
        """
        self._out = np.zeros((ARENA_CALLS * self._max_rows, engine.N_COLS))
        self._last_row0 = len(self._out) - self._max_rows  # the last row a call may start at
        self._rows_ro = self._out.view()
        self._rows_ro.setflags(write=False)
        self._row0 = 0
        self._ist[engine.I_ROW0] = 0
        self._args = (self._cmd, self._st, self._par, self._ist, self._tables, self._noise, self._out)

    def _rows_to_samples(self, row0: int, rows: int, samples: list[Sample]) -> None:
        """Build sample objects from the ``rows`` rows the kernel wrote from ``row0`` on."""
        ro = self._rows_ro
        append = samples.append
        for i, row in enumerate(ro[row0 : row0 + rows].tolist(), row0):
            kind = row[0]
            if kind == 0.0:  # engine.KIND_IMU, the common case first
                append(ImuSample(row[1], self._imu_dt_s, ro[i, 2:5], ro[i, 5:8], row[8]))
            elif kind == engine.KIND_MAG:
                append(MagSample(row[1], ro[i, 2:5]))
            elif kind == engine.KIND_BARO:
                append(BaroSample(row[1], row[2], row[3], self._baro_temp_c))
            elif kind == engine.KIND_FLOW:
                gyro = ro[i, 5:8] if self._flow_has_gyro else None
                append(FlowSample(row[1], row[2], ro[i, 3:5], gyro, int(row[8])))
            elif kind == engine.KIND_RANGE:
                rmin, rmax = self._range_limits
                append(RangeSample(row[1], row[2], rmin, rmax, row[3] != 0.0))
            elif kind == engine.KIND_POWER:
                append(BatterySample(row[1], row[2], row[3], row[4]))
            else:
                self._gps_epoch(row[1], ro[i, 2:5], ro[i, 5:8])

    def _gps_epoch(self, t_pps: float, pos_ned: np.ndarray, vel_ned: np.ndarray) -> None:
        """Queue one measured epoch for delivery, applying the scenario's faults."""
        cfg = self.config.gps
        faults = self.scenario.faults
        lost = t_pps < cfg.time_to_first_fix_s or any(f.t_start_s <= t_pps < f.t_end_s for f in faults.gps_loss)
        jitter = self._rngs["gps_delivery"].uniform(-cfg.latency_jitter_s, cfg.latency_jitter_s)
        pos = np.array(pos_ned)
        for j in faults.gps_jump:
            if j.t_s <= t_pps < j.t_s + j.duration_s:
                b = math.radians(j.bearing_deg)
                pos += (j.offset_m * math.cos(b), j.offset_m * math.sin(b), j.vertical_m)
        quality = (3, cfg.satellites, cfg.eph_m, cfg.epv_m, cfg.sacc_mps)
        if self._sky is not None:
            height_m = self._cg_height_m - float(self._x[dynamics.I_POS + 2])
            quality = self._sky.epoch(t_pps, height_m, pos)
        for d in faults.gps_degraded:
            if d.t_start_s <= t_pps < d.t_end_s:
                rng = self._rngs["gps_delivery"]
                sigma = (d.extra_noise_horizontal_m, d.extra_noise_horizontal_m, d.extra_noise_vertical_m)
                pos += rng.standard_normal(3) * sigma
                vel_ned = _frozen(vel_ned + d.extra_vel_noise_mps * rng.standard_normal(3))
                quality = (3, d.satellites, d.eph_m, d.epv_m, d.sacc_mps)
        self._gps_pending.append(_PendingFix(t_pps + cfg.latency_s + jitter, t_pps, pos, vel_ned, lost, quality))

    def _deliver_gps(self, t_end_s: float, samples: list[Sample]) -> None:
        """Insert the fixes that have arrived by t_end_s into samples, in arrival order.

        The geodetic conversion (pymap3d) costs ~0.1 ms a call whatever the batch size, so it runs
        only when a due fix is not converted yet, and then for every fix queued so far: a
        fix already measured but not yet due is converted together with the one being
        delivered, and the next delivery needs no call (one call per two fixes at 10 Hz).
        """
        pending = self._gps_pending
        if any(f.geodetic is None and not f.lost for f in pending if f.arrival_s <= t_end_s):
            todo = [f for f in pending if f.geodetic is None and not f.lost]
            lat, lon, alt = geodesy.ned_to_geodetic(np.array([f.pos_ned for f in todo]), self.home)
            for f, la, lo, al in zip(todo, lat.tolist(), lon.tolist(), alt.tolist()):
                f.geodetic = (la, lo, al)
        while pending and pending[0].arrival_s <= t_end_s:
            f = pending.popleft()
            if f.lost:
                lat, lon, alt = self._last_fix
                no_fix = (0, NO_FIX_SATELLITES, NO_FIX_ACCURACY, NO_FIX_ACCURACY, NO_FIX_ACCURACY)
                sample = GpsSample(f.arrival_s, f.t_pps_s, lat, lon, alt, _ZERO3, *no_fix)
            else:
                lat, lon, alt = self._last_fix = f.geodetic
                sample = GpsSample(f.arrival_s, f.t_pps_s, lat, lon, alt, f.vel_ned, *f.quality)
            samples.insert(bisect.bisect_right(samples, sample.t_s, key=_arrival), sample)


class _Sky:
    """What a real receiver reports as the sky moves: satellites used, the accuracies they give,
    short drops to a 2D fix, and multipath near the ground (`GpsConfig` sky keys).

    Draws from its own generator, so turning it on leaves every other noise stream as it was.
    """

    def __init__(self, cfg: GpsConfig, rng: np.random.Generator) -> None:
        self._cfg, self._rng = cfg, rng
        self._used = cfg.satellites
        self._drop_until_s = -math.inf
        self._p_step = 0.1 / cfg.rate_hz  # one satellite change per ~10 s
        self._p_drop = cfg.fix_drops_per_hour / 3600.0 / cfg.rate_hz

    @staticmethod
    def wanted(cfg: GpsConfig) -> bool:
        return cfg.sky_satellites_spread > 0 or cfg.fix_drops_per_hour > 0.0 or cfg.multipath_noise_m > 0.0

    def epoch(self, t_s: float, height_m: float, pos_ned: np.ndarray) -> tuple[int, int, float, float, float]:
        """The reported (fix type, satellites, eph, epv, sAcc) of one epoch; adds multipath to pos_ned."""
        cfg, rng = self._cfg, self._rng
        u = rng.random(3)
        if u[0] < self._p_step and cfg.sky_satellites_spread:
            lo, hi = cfg.satellites - cfg.sky_satellites_spread, cfg.satellites + cfg.sky_satellites_spread
            self._used = min(max(self._used + (1 if u[1] < 0.5 else -1), lo), hi)
        if u[2] < self._p_drop:
            self._drop_until_s = t_s + cfg.fix_drop_s
        if cfg.multipath_noise_m > 0.0 and height_m < cfg.multipath_height_m:
            pos_ned[:2] += cfg.multipath_noise_m * (1.0 - height_m / cfg.multipath_height_m) * rng.standard_normal(2)
        k = math.sqrt(cfg.satellites / max(self._used, 1))
        fix = 2 if t_s < self._drop_until_s else 3
        return fix, self._used, cfg.eph_m * k, cfg.epv_m * k, cfg.sacc_mps * k


@dataclass(slots=True)
class _PendingFix:
    """A measured GPS epoch waiting for its arrival time."""

    arrival_s: float
    t_pps_s: float
    pos_ned: np.ndarray
    vel_ned: np.ndarray
    lost: bool
    quality: tuple[int, int, float, float, float]  # fix type, satellites, eph, epv, sacc
    geodetic: tuple[float, float, float] | None = None


_ZERO3 = _frozen(np.zeros(3))


def _arrival(sample: Sample) -> float:
    return sample.t_s


__all__ = ["ConfigError", "InitialState", "TruthState", "World", "WorldConfig"]
