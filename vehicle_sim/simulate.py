"""The closed loop, headless and deterministic: world + sensors + estimator + control + autopilot.

Two forms:

- `Simulation`: the steppable pair (`World`, `FlightComputer`) advanced in 4 ms
  ticks (one IMU sample each). The real-time MAVLink runner paces `step()` and
  talks to ``sim.fc.autopilot``; tests drive it directly.
- `simulate(...)`: runs a `Simulation` for a duration with a command script
  (by default: take off, or start the mission, as soon as the arming checks
  pass) and returns `SimResult`, frozen time histories of truth, estimate,
  setpoints and aid-source status, plus the event log. No I/O.

The flight computer sees only sensor samples, the battery included (the
world's power module, `BatterySample` at 10 Hz); nothing reads truth but the
histories.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from vehicle_sim.autopilot.commander import Autopilot
from vehicle_sim.autopilot.flight_computer import FlightComputer, NavEstimator
from vehicle_sim.autopilot.mission import POSITION_COMMANDS, MissionItem
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import AutopilotStatus, CommandResult, Event
from vehicle_sim.control.vehicle import VehicleModel
from vehicle_sim import geodesy
from vehicle_sim.geodesy import Home
from vehicle_sim.nav.aiding.common import AidStatus
from vehicle_sim.scenario import Scenario
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.world import World, WorldConfig

#: One closed-loop tick: the IMU period, s.
TICK_S = 0.004


def vehicle_model_from_airframe(airframe: Airframe) -> VehicleModel:
    """The flight computer's airframe configuration matching the world's airframe."""
    return VehicleModel(
        mass_kg=airframe.mass_kg,
        inertia_kg_m2=airframe.inertia_kg_m2,
        arm_offset_m=airframe.motor_offset_m,
        thrust_coeff_n_per_rad2_s2=airframe.thrust_coeff_n_per_rad2_s2,
        torque_ratio_m=airframe.yaw_moment_ratio_m,
        omega_max_rad_s=airframe.omega_max_rad_s,
    )


class Simulation:
    """World and flight computer in lockstep, advanced one 4 ms tick at a time.

    Args:
        mission: items to store before flight (refused items raise ValueError).
        scenario: wind and faults (default: calm, no faults).
        params: parameter table or overrides (name -> value).
        seed: the world's random seed.
        world_config: vehicle and sensor models (default `WorldConfig()`).
        home: the site (default: the paper's, Nanjing).
        estimator_factory: builds the estimator from the world (tests use a
            truth-fed one); default the SR-CDKF tuned by the CDKF_* parameters.
        fence, rally: geofence and rally-point items (MISSION_TYPE_FENCE / RALLY)
            to store before flight, as an upload would.

    Raises:
        ValueError: a mission, fence or rally item or a parameter override is refused (with the reason).
    """

    def __init__(
        self,
        mission: Sequence[MissionItem] = (),
        scenario: Scenario | None = None,
        params: ParamStore | Mapping[str, float] | None = None,
        seed: int = 0,
        world_config: WorldConfig | None = None,
        home: Home | None = None,
        estimator_factory: Callable[[World], NavEstimator] | None = None,
        *,
        fence: Sequence[MissionItem] = (),
        rally: Sequence[MissionItem] = (),
    ) -> None:
        store = params if isinstance(params, ParamStore) else ParamStore(params)
        self.world = World(config=world_config, seed=seed, scenario=scenario, home=home)
        estimator = estimator_factory(self.world) if estimator_factory else None
        self.fc = FlightComputer(store, estimator, vehicle_model_from_airframe(self.world.airframe))
        if mission:
            result, reason = self.fc.autopilot.set_mission(mission)
            if reason:
                raise ValueError(f"mission refused ({result.name}): {reason}")
        for what, items, store_items in (("fence", fence, self.fc.autopilot.set_fence),
                                         ("rally points", rally, self.fc.autopilot.set_rally)):  # fmt: skip
            result, reason = store_items(items)
            if reason:
                raise ValueError(f"{what} refused ({result.name}): {reason}")

    @property
    def autopilot(self) -> Autopilot:
        """The flight computer's autopilot (the command API)."""
        return self.fc.autopilot

    @property
    def t_s(self) -> float:
        """Simulated time, s."""
        return self.world.t_s

    @property
    def nav_origin_ned_m(self) -> np.ndarray:
        """The estimator's NED origin in the world's NED frame, m (3,); zeros before it has one.

        Add it to an estimate-frame position to compare with truth (the origin is
        the estimator's first GPS fix, so it carries the receiver's bias then).
        """
        nav = self.fc.nav
        if nav.origin_lat_deg is None:
            out = np.zeros(3)
        else:
            out = geodesy.geodetic_to_ned(nav.origin_lat_deg, nav.origin_lon_deg, nav.origin_alt_m, self.world.home)
        out.setflags(write=False)
        return out

    def step(self) -> None:
        """Advance world and flight computer by one tick (4 ms)."""
        world = self.world
        fc = self.fc
        for sample in world.advance(world.t_s + TICK_S, fc.motor_cmd_rad_s):
            fc.handle(sample)

    def run_until(self, t_end_s: float) -> None:
        """Step until the simulated time reaches `t_end_s`.

        `step`'s body inline: at 250 Hz a call and a second `World.t_s` per tick show.
        """
        world = self.world
        fc = self.fc
        t_stop = t_end_s - 1e-9
        while (t := world.t_s) < t_stop:
            for sample in world.advance(t + TICK_S, fc.motor_cmd_rad_s):
                fc.handle(sample)


class Action(Enum):
    """A scripted operator command for `simulate`."""

    TAKEOFF = "takeoff"  # arm, then TAKEOFF to `value` m (NaN: MIS_TAKEOFF_ALT)
    START_MISSION = "start_mission"  # MISSION_START from the current item (arms)
    HOLD = "hold"
    LAND = "land"
    RTL = "rtl"
    DISARM = "disarm"


@dataclass(frozen=True, slots=True)
class ScheduledCommand:
    """An operator command at a time.

    Attributes:
        t_s: when to send it, s.
        action: what to send.
        value: argument (takeoff altitude above home, m).
        retry_until_accepted: resend every 0.5 s until accepted (e.g. arming
            while the estimator aligns).
    """

    t_s: float
    action: Action
    value: float = math.nan
    retry_until_accepted: bool = False


def _send(ap: Autopilot, cmd: ScheduledCommand) -> CommandResult:
    if cmd.action == Action.TAKEOFF:
        result = ap.arm()
        return ap.takeoff(cmd.value) if result.accepted else result
    if cmd.action == Action.START_MISSION:
        return ap.start_mission()
    return {
        Action.HOLD: ap.hold,
        Action.LAND: ap.land,
        Action.RTL: ap.rtl,
        Action.DISARM: ap.disarm,
    }[cmd.action]()


@dataclass(frozen=True, slots=True)
class TruthHistory:
    """True state at the log instants (N rows).

    Attributes:
        pos_ned_m, vel_ned_mps: (N, 3). q_wxyz: (N, 4). omega_body_rad_s: (N, 3).
        wind_ned_mps: (N, 3). on_ground: (N,) bool. battery_remaining: (N,).
        gps_bias_ned_m: (N, 3) the GPS receiver's slowly correlated error.
    """

    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    omega_body_rad_s: np.ndarray
    wind_ned_mps: np.ndarray
    on_ground: np.ndarray
    battery_remaining: np.ndarray
    gps_bias_ned_m: np.ndarray


@dataclass(frozen=True, slots=True)
class EstimateHistory:
    """The navigation solution the controllers flew on (N rows).

    Attributes:
        pos_ned_m, vel_ned_mps: (N, 3). q_wxyz: (N, 4).
        gyro_bias_rad_s, accel_bias_mps2: (N, 3).
        pos_horiz_accuracy_m, pos_vert_accuracy_m: (N,).
        healthy: (N,) bool, all validity flags set.
    """

    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    gyro_bias_rad_s: np.ndarray
    accel_bias_mps2: np.ndarray
    pos_horiz_accuracy_m: np.ndarray
    pos_vert_accuracy_m: np.ndarray
    healthy: np.ndarray


@dataclass(frozen=True, slots=True)
class SetpointHistory:
    """Controller setpoints and vehicle state (N rows).

    Attributes:
        pos_sp_ned_m, vel_ff_ned_mps, vel_des_ned_mps: (N, 3) guidance setpoint,
            its feed-forward, and the position loop's velocity demand.
        q_des_wxyz: (N, 4) attitude setpoint. thrust_n: (N,) collective.
        motor_cmd_rad_s: (N, 4).
        mode_sub: (N,) PX4 AUTO sub-mode (`FlightMode.sub`).
        armed: (N,) bool. landed_state: (N,) MAV_LANDED_STATE.
        mission_seq: (N,) current mission item.
    """

    pos_sp_ned_m: np.ndarray
    vel_ff_ned_mps: np.ndarray
    vel_des_ned_mps: np.ndarray
    q_des_wxyz: np.ndarray
    thrust_n: np.ndarray
    motor_cmd_rad_s: np.ndarray
    mode_sub: np.ndarray
    armed: np.ndarray
    landed_state: np.ndarray
    mission_seq: np.ndarray


@dataclass(frozen=True, slots=True)
class AidHistory:
    """One aiding source's status records, one per measurement it processed.

    Attributes:
        source: the estimator's name for it (``gps_p``, ``baro``, ...).
        t_s: (M,) time of each record, s.
        innovation, innovation_var, test_ratio: (M, ny).
        fused, rejected: (M,) bool.
    """

    source: str
    t_s: np.ndarray
    innovation: np.ndarray
    innovation_var: np.ndarray
    test_ratio: np.ndarray
    fused: np.ndarray
    rejected: np.ndarray


@dataclass(frozen=True, slots=True)
class SimResult:
    """Everything a closed-loop run produced.

    Attributes:
        t_s: (N,) log instants, s.
        truth, estimate, setpoints: the time histories.
        aid: one `AidHistory` per aiding source.
        events: the autopilot's event log.
        final_status: the autopilot's state at the end.
        mission: the mission flown.
        mission_ned_m: (len(mission), 3) each item's position in the estimator's
            NED frame as the autopilot resolved it (NaN rows for items without one).
        nav_origin_ned_m: (3,) the estimator's NED origin in the world's NED frame
            (its first GPS fix carries the receiver's bias); add it to an
            estimate-frame position to compare it with truth. Zeros without an origin.
        exit_reason: "duration" or "landed" (disarmed after a flight).
    """

    t_s: np.ndarray
    truth: TruthHistory
    estimate: EstimateHistory
    setpoints: SetpointHistory
    aid: tuple[AidHistory, ...]
    events: tuple[Event, ...]
    final_status: AutopilotStatus
    mission: tuple[MissionItem, ...]
    mission_ned_m: np.ndarray
    nav_origin_ned_m: np.ndarray
    exit_reason: str

    def aid_source(self, name: str) -> AidHistory:
        """The records of one aiding source (KeyError if the estimator has none)."""
        for a in self.aid:
            if a.source == name:
                return a
        raise KeyError(name)


class _Recorder:
    """Row-wise logging into lists, frozen into arrays at the end."""

    def __init__(self) -> None:
        self.rows: dict[str, list] = {}

    def add(self, **values) -> None:
        for k, v in values.items():
            self.rows.setdefault(k, []).append(v)

    def array(self, key: str, dtype=float) -> np.ndarray:
        a = np.array(self.rows.get(key, []), dtype=dtype)
        a.setflags(write=False)
        return a


class _AidLog:
    """Each aiding source's status records, kept as columns.

    Columns of arrays, floats and bools rather than the `AidStatus` objects:
    a 9-minute flight makes ~150,000 records, and as objects every full
    garbage collection would walk them all (about 8 % of the run).
    """

    def __init__(self) -> None:
        self._seen: dict[str, object] = {}
        self._cols: dict[str, tuple[list, ...]] = {}

    def update(self, t_s: float, aid: Mapping[str, AidStatus]) -> None:
        """Record every source whose status changed since the last call (skipping never-tried ones)."""
        seen = self._seen
        for name, status in aid.items():
            if seen.get(name) is status:
                continue
            seen[name] = status
            if status.t_last_fuse_s > -math.inf or status.rejected:
                cols = self._cols.get(name)
                if cols is None:
                    cols = self._cols[name] = ([], [], [], [], [], [])
                t, inn, ivar, tr, fused, rejected = cols
                t.append(t_s)
                inn.append(status.innovation)
                ivar.append(status.innovation_var)
                tr.append(status.test_ratio)
                fused.append(status.fused)
                rejected.append(status.rejected)

    def histories(self) -> tuple[AidHistory, ...]:
        """Stack each source's records; vectors of varying size (3-axis vs heading-only
        magnetometer) are NaN-padded to the widest."""
        return tuple(
            AidHistory(name, _frozen(t), _padded(inn), _padded(ivar), _padded(tr), _frozen(fused, bool),
                       _frozen(rejected, bool))
            for name, (t, inn, ivar, tr, fused, rejected) in self._cols.items()
        )


def _frozen(values: list, dtype=float) -> np.ndarray:
    a = np.array(values, dtype=dtype)
    a.setflags(write=False)
    return a


def _padded(vectors: list[np.ndarray]) -> np.ndarray:
    """(M, widest) from M vectors, NaN where a vector is shorter; each width stacked at once."""
    sizes = np.array([len(v) for v in vectors])
    a = np.full((len(vectors), int(sizes.max(initial=0))), np.nan)
    for size in np.unique(sizes).tolist():
        idx = np.flatnonzero(sizes == size)
        a[idx, :size] = np.array([vectors[i] for i in idx.tolist()], dtype=float).reshape(len(idx), size)
    a.setflags(write=False)
    return a


def simulate(
    mission: Sequence[MissionItem] = (),
    scenario: Scenario | None = None,
    params: ParamStore | Mapping[str, float] | None = None,
    duration_s: float = 60.0,
    seed: int = 0,
    commands: Sequence[ScheduledCommand] | None = None,
    gcs_link_until_s: float | None = None,
    log_rate_hz: float = 25.0,
    stop_when_landed: bool = True,
    world_config: WorldConfig | None = None,
    home: Home | None = None,
    estimator_factory: Callable[[World], NavEstimator] | None = None,
    *,
    fence: Sequence[MissionItem] = (),
    rally: Sequence[MissionItem] = (),
) -> SimResult:
    """Fly one closed-loop run and return its histories.

    Args:
        mission: the mission (validated first; refused items raise ValueError).
        scenario: wind and faults.
        params: parameter table or overrides.
        duration_s: simulated time limit, s.
        seed: random seed (same seed, same run).
        commands: the operator script; None means "as soon as the arming checks
            pass, start the mission (or, without one, take off to MIS_TAKEOFF_ALT)".
        gcs_link_until_s: a ground station sends heartbeats at 1 Hz until this
            time (None: no ground station, so no link-loss failsafe).
        log_rate_hz: history sampling rate.
        stop_when_landed: end the run when the vehicle disarms after a flight.
        world_config, home, estimator_factory, fence, rally: see `Simulation`.

    Returns:
        The `SimResult`.

    Raises:
        ValueError: a bad duration or log rate, a refused mission item or parameter.
    """
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s}")
    if not (math.isfinite(log_rate_hz) and 0.0 < log_rate_hz <= 1.0 / TICK_S):
        raise ValueError(f"log_rate_hz must be in (0, {1.0 / TICK_S:.0f}], got {log_rate_hz}")
    sim = Simulation(mission, scenario, params, seed, world_config, home, estimator_factory, fence=fence, rally=rally)
    if commands is None:
        action = Action.START_MISSION if mission else Action.TAKEOFF
        commands = (ScheduledCommand(0.0, action, retry_until_accepted=True),)
    pending = sorted(commands, key=lambda c: c.t_s)
    ap = sim.autopilot
    fc = sim.fc
    rec = _Recorder()
    aid_log = _AidLog()
    estimator_aid = getattr(fc.estimator, "aid", None)
    log_every = max(1, round(1.0 / (log_rate_hz * TICK_S)))
    n_ticks = int(round(duration_s / TICK_S))
    t_next_hb = 0.0
    flew = False
    exit_reason = "duration"
    world = sim.world
    for k in range(n_ticks):
        t = world.t_s
        while pending and pending[0].t_s <= t + 1e-9:
            cmd = pending.pop(0)
            if not _send(ap, cmd).accepted and cmd.retry_until_accepted:
                pending.insert(0, ScheduledCommand(t + 0.5, cmd.action, cmd.value, True))
                pending.sort(key=lambda c: c.t_s)
                break
        if gcs_link_until_s is not None and t <= gcs_link_until_s and t >= t_next_hb:
            ap.on_gcs_heartbeat()
            t_next_hb += 1.0
        sim.step()
        if estimator_aid is not None:
            aid_log.update(world.t_s, estimator_aid)
        if k % log_every == 0:
            _log(rec, sim)
        flew = flew or ap.in_air
        if stop_when_landed and flew and not ap.armed:
            _log(rec, sim)
            exit_reason = "landed"
            break
    return SimResult(
        t_s=rec.array("t"),
        truth=TruthHistory(
            pos_ned_m=rec.array("pos"),
            vel_ned_mps=rec.array("vel"),
            q_wxyz=rec.array("q"),
            omega_body_rad_s=rec.array("omega"),
            wind_ned_mps=rec.array("wind"),
            on_ground=rec.array("on_ground", bool),
            battery_remaining=rec.array("battery"),
            gps_bias_ned_m=rec.array("gps_bias"),
        ),
        estimate=EstimateHistory(
            pos_ned_m=rec.array("nav_pos"),
            vel_ned_mps=rec.array("nav_vel"),
            q_wxyz=rec.array("nav_q"),
            gyro_bias_rad_s=rec.array("nav_bg"),
            accel_bias_mps2=rec.array("nav_ba"),
            pos_horiz_accuracy_m=rec.array("nav_eph"),
            pos_vert_accuracy_m=rec.array("nav_epv"),
            healthy=rec.array("nav_ok", bool),
        ),
        setpoints=SetpointHistory(
            pos_sp_ned_m=rec.array("p_sp"),
            vel_ff_ned_mps=rec.array("v_ff"),
            vel_des_ned_mps=rec.array("v_des"),
            q_des_wxyz=rec.array("q_des"),
            thrust_n=rec.array("thrust"),
            motor_cmd_rad_s=rec.array("motors"),
            mode_sub=rec.array("mode", int),
            armed=rec.array("armed", bool),
            landed_state=rec.array("landed", int),
            mission_seq=rec.array("seq", int),
        ),
        aid=aid_log.histories(),
        events=ap.events_since(0),
        final_status=ap.status(),
        mission=ap.mission.items,
        mission_ned_m=_mission_ned(ap),
        nav_origin_ned_m=sim.nav_origin_ned_m,
        exit_reason=exit_reason,
    )


def _mission_ned(ap: Autopilot) -> np.ndarray:
    rows = [
        ap.item_to_ned(item) if item.command in POSITION_COMMANDS else (math.nan,) * 3
        for item in ap.mission.items
    ]
    out = np.array(rows, dtype=float).reshape(-1, 3)
    out.setflags(write=False)
    return out


def _log(rec: _Recorder, sim: Simulation) -> None:
    truth = sim.world.truth
    fc = sim.fc
    nav = fc.nav
    ap = fc.autopilot
    ctrl = fc.controller
    g = fc.guidance
    rec.add(
        t=truth.t_s,
        pos=truth.pos_ned_m,
        vel=truth.vel_ned_mps,
        q=truth.q_wxyz,
        omega=truth.omega_body_rad_s,
        wind=truth.wind_ned_mps,
        on_ground=truth.on_ground,
        battery=truth.battery_remaining,
        gps_bias=truth.gps_bias_ned_m,
        nav_pos=nav.pos_ned_m,
        nav_vel=nav.vel_ned_mps,
        nav_q=nav.q_wxyz,
        nav_bg=nav.gyro_bias_rad_s,
        nav_ba=nav.accel_bias_mps2,
        nav_eph=nav.pos_horiz_accuracy_m,
        nav_epv=nav.pos_vert_accuracy_m,
        nav_ok=nav.healthy,
        p_sp=g.p_sp_ned_m.copy(),
        v_ff=g.v_ff_ned_mps.copy(),
        v_des=ctrl.pos_out[7:10].copy(),
        q_des=ctrl.pos_out[3:7].copy(),
        thrust=float(ctrl.att_log[6]),
        motors=fc.motor_cmd_rad_s.copy(),
        mode=ap.mode.sub,
        armed=ap.armed,
        landed=int(ap.landed_state),
        seq=ap.mission.current,
    )


__all__ = [
    "Action",
    "AidHistory",
    "EstimateHistory",
    "ScheduledCommand",
    "SetpointHistory",
    "SimResult",
    "Simulation",
    "TruthHistory",
    "simulate",
]
