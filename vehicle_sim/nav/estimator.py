"""The navigation estimator the flight computer calls: samples in, NavSolution out.

``Estimator.handle(sample)`` takes any ``vehicle_sim.samples.Sample``:

1. garbage (non-finite, out-of-range, time going backwards) is refused at the
   door and counted in ``refused``;
2. until aligned, samples feed the alignment (``alignment.py``; tilt-only without a
   compass, GPS then held back until ``aiding/yaw_gsf.py`` has the heading from GPS
   velocity); the NED origin is set by the GPS source (``aiding/gps.py``);
3. then each IMU window runs the time update and each other sample its aiding
   source (``aiding/``, one object per source, written once against the
   ``core.FilterCore`` protocol), asynchronously, in arrival order (1.7); GPS goes
   through the delay buffer (``delay.py``) unless ``naive_gps``.

The core filter is the SR-CDKF (``kind="srcdkf"``) or the EKF baseline
(``kind="ekf"``), on the attitude mode ``"error15"`` (default) or ``"additive16"``.
Divergence (a non-finite state or factor) restores the last good state with the
initial covariance, raises a fault flag and counts a reset: NaN never leaves.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav import health
from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding.accel import AccelAiding, prepare_accel
from vehicle_sim.nav.aiding.baro import BaroAiding
from vehicle_sim.nav.aiding.common import AidStatus, never_status
from vehicle_sim.nav.aiding.flow import FlowAiding
from vehicle_sim.nav.aiding.gps import GpsAiding
from vehicle_sim.nav.aiding.mag import MagAiding
from vehicle_sim.nav.aiding.range import RangeAiding
from vehicle_sim.nav.aiding.yaw_gsf import YawGsf
from vehicle_sim.nav.alignment import StaticAlignment
from vehicle_sim.nav.bias_learning import AccelBiasLearning
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.core import FilterCore, covariance15, set_covariance15, to_mode
from vehicle_sim.nav.datum import datum_covariance15, gps_datum_variances_m2
from vehicle_sim.nav.delay import DelayBuffer, Slot, replay_windows
from vehicle_sim.nav.door import refusal
from vehicle_sim.nav.ekf import InsEkf
from vehicle_sim.nav.ins import (
    GRAVITY_MPS2, HEALTH_BIAS_LIMIT, HEALTH_NONFINITE, InsSrcdkf, lowpass_step, norm,
)
from vehicle_sim.nav.process_noise import ProcessNoise
from vehicle_sim.nav.solution import (
    NavSolution, aligned_solution, position_accuracy_m, solution_validity, unaligned_solution,
)
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

__all__ = ["Estimator", "position_accuracy_m", "solution_validity"]

_FILTERS = {"srcdkf": InsSrcdkf, "ekf": InsEkf}
_AID_SIZES = {"gps_p": 3, "gps_v": 3, "mag": 1, "baro": 1, "flow": 2, "accel": 3, "hagl": 1}


class Estimator:
    """Navigation filter facade.

    Args:
        kind: "srcdkf" or "ekf".
        attitude: "error15" or "additive16".
        config: tuning; defaults to ``NavConfig()``.
        naive_gps: fuse GPS as if measured at arrival (the delay comparison).

    Raises:
        ValueError: on an unknown kind/attitude, or EKF with additive16.
    """

    def __init__(
        self, kind: str = "srcdkf", attitude: str = "error15", config: NavConfig | None = None,
        naive_gps: bool = False,
    ) -> None:
        if kind not in _FILTERS:
            raise ValueError(f"kind must be one of {sorted(_FILTERS)}, got {kind!r}")
        if attitude not in st.ATTITUDE_MODES:
            raise ValueError(f"attitude must be one of {sorted(st.ATTITUDE_MODES)}, got {attitude!r}")
        if kind == "ekf" and attitude != "error15":
            raise ValueError("the EKF baseline implements attitude='error15' only")
        self.kind = kind
        self.attitude = attitude
        self.mode = st.ATTITUDE_MODES[attitude]
        self.cfg = c = config or NavConfig()
        self.naive_gps = naive_gps or not c.gps_delay_compensation
        self._bias_limits = (c.accel_bias_limit_mps2, c.gyro_bias_limit_rad_s)
        self.filt: FilterCore | None = None
        self.t_s = 0.0
        self.refused: dict[str, int] = {}
        self.resets = 0
        self.fault_flags = 0
        self.replayed_windows = 0
        self.noise = ProcessNoise(c, self.mode)
        self.bias_learning = AccelBiasLearning(c, self.mode)
        self.alignment = StaticAlignment(c)
        self._buffer = DelayBuffer(c.buffer_slots)
        self._last_imu_t: float | None = None
        self._accel_lp: np.ndarray | None = None
        self._gyro_lp = np.zeros(3)
        self._gyro_rate_lp = np.zeros(3)
        self._lowpass_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # set by the first IMU sample
        self._impact_until_s = -math.inf
        lo, hi = GRAVITY_MPS2 - c.accel_impact_mps2, GRAVITY_MPS2 + c.accel_impact_mps2
        self._impact_band_m2s4 = (max(lo, 0.0) ** 2, hi * hi)  # |f|^2 outside it: an impact
        self._last_ordinary_accel = np.array([0.0, 0.0, -GRAVITY_MPS2])
        self._last_good_x: np.ndarray | None = None
        self._P0: np.ndarray | None = None
        self._solution: NavSolution | None = None  # built on demand, dropped on every change
        self._gps_datum_var_m2 = gps_datum_variances_m2(c)
        self.aid: dict[str, AidStatus] = {name: never_status(ny) for name, ny in _AID_SIZES.items()}
        self.gps, self.mag, self.baro = GpsAiding(self.aid, c), MagAiding(self.aid, c), BaroAiding(self.aid, c)
        self.flow, self.accel, self.range = FlowAiding(self.aid, c), AccelAiding(self.aid, c), RangeAiding(self.aid, c)
        # The heading from GPS velocity, run only while wanted (it costs): after a tilt-only
        # alignment until it has the heading, and from a magnetometer rejection until it fuses again.
        self.yaw_gsf: YawGsf | None = None
        self.awaiting_heading = False  # aligned tilt-only: GPS held back until yaw_gsf has the heading

    # ------------------------------------------------------------ public API
    @property
    def aligned(self) -> bool:
        """True once the static alignment has initialised the filter."""
        return self.filt is not None

    @property
    def origin(self) -> geodesy.Home | None:
        """The NED origin (the GPS source's), None before it is set."""
        return self.gps.origin

    def handle(self, sample: object) -> None:
        """Take one sensor sample of any type; refuse and count garbage."""
        reason = refusal(sample, self._last_imu_t)
        if reason is not None:
            self.refused[reason] = self.refused.get(reason, 0) + 1
            return
        self._solution = None
        if isinstance(sample, ImuSample):
            self._on_imu(sample)
        elif isinstance(sample, MagSample):
            self._on_mag(sample)
        elif isinstance(sample, GpsSample):
            self._on_gps(sample)
        elif isinstance(sample, BaroSample):
            self._on_baro(sample)
        elif isinstance(sample, FlowSample):
            self._on_flow(sample)
        elif isinstance(sample, RangeSample):
            self.range.on_range(self.filt, sample)

    def solution(self) -> NavSolution:
        """The current estimate (all validity flags False before alignment)."""
        if self.filt is None:
            return unaligned_solution(self.t_s, self.origin)
        if self._solution is None:
            self._solution = aligned_solution(self.t_s, self.filt.x, self.pos_variances_m2(), self.fault_flags,
                                              self.aid, self.cfg.valid_timeout_s, self.origin)
        return self._solution

    def pos_variances_m2(self) -> np.ndarray:
        """N, E, D position variances against truth: the filter's plus the GPS datum's, m^2 (3,)."""
        return self.filt.pos_variances() + self._gps_datum_var_m2

    def status(self) -> health.EstimatorHealth:
        """The ESTIMATOR_STATUS-shaped health summary."""
        P = self.covariance() if self.filt is not None else np.full((st.N_ERR15,) * 2, np.inf)
        flags = 0 if self.filt is None else health.status_flags(
            self.t_s, self.aid, self.fault_flags, self.range.measuring(self.t_s, self.cfg.no_aid_timeout_s),
            self.cfg.no_aid_timeout_s, self.cfg.valid_timeout_s)
        return health.summarise(self.t_s, flags, self.aid, P[st.E_POS, st.E_POS], self.fault_flags,
                                self.resets, sum(self.refused.values()))

    def covariance(self) -> np.ndarray:
        """Error-state covariance in the error15 layout (15, 15): p, v, dtheta, b_a, b_g.

        The filter's covariance plus the datum errors it runs relative to (``datum.py``),
        so it describes the error against truth.
        """
        if self.filt is None:
            raise RuntimeError("estimator not aligned yet")
        return covariance15(self.filt) + datum_covariance15(self.cfg, self.filt.x[st.QUAT],
                                                            self.mag.field_ref_ned_gauss)

    def reset_yaw(self, yaw_rad: float, yaw_std_rad: float) -> None:
        """Set the yaw (keeping roll/pitch) and its 1-sigma; kept in the delay buffer, so GPS replays re-apply it."""
        if self.filt is None:
            raise RuntimeError("estimator not aligned yet")
        self._solution = None
        self._event(lambda: self.mag.reset_yaw(self.filt, yaw_rad, yaw_std_rad))

    # ------------------------------------------------------------ time update
    def _on_imu(self, s: ImuSample) -> None:
        self._last_imu_t = s.t_s
        gyro = np.asarray(s.gyro_rad_s, dtype=float)
        accel = np.asarray(s.accel_mps2, dtype=float)
        if self.filt is None:
            self._lowpass(gyro, accel, s.dt_s)
            self._align_step(s)
            return
        self.t_s = s.t_s
        dt = s.dt_s
        sigma, Sq = self.noise.step(dt, self.filt.x[st.QUAT])
        accel_noise = None
        a2 = accel.dot(accel)
        if a2 > self._impact_band_m2s4[1] or a2 < self._impact_band_m2s4[0]:
            # An impact: integrating it (clipped, most likely) through the attitude sigma
            # points would tie a wrong velocity to the attitude. Propagate on the last
            # ordinary sample instead and let the noise cover what the impulse may be.
            self._impact_until_s = s.t_s + self.cfg.accel_impact_hold_s
            accel_noise = np.maximum(sigma[st.NOISE_ACCEL], np.abs(accel - self._last_ordinary_accel))
            sigma = np.concatenate([accel_noise, sigma[st.NOISE_GYRO]])
            accel = self._last_ordinary_accel
        else:
            self._last_ordinary_accel = accel
        code = self.filt.imu_tick(gyro, accel, dt, sigma, Sq, self._lowpass_state,
                                  min(1.0, dt / self.cfg.accel_lowpass_tau_s), *self._bias_limits)
        self._housekeeping(code)
        if self.cfg.accel_bias_learn_inhibit:  # which bias states updates may move now (bias_learning.py)
            self.filt.gain_hold = self.bias_learning.hold(s.t_s, self.filt.x, self._accel_lp, self._gyro_lp,
                                                          self._recent("gps_p", "gps_v", "flow"))
        self._buffer.push(s.t_s, gyro, accel, dt, self.filt.snapshot(), accel_noise)
        if self.yaw_gsf is not None:
            self.yaw_gsf.add_imu(s.t_s, self.filt.x, gyro, accel, dt)
        self.flow.add_imu(s.t_s, gyro)
        if self.accel.due(s.t_s):
            hold = ("accel: held after an impact" if s.t_s < self._impact_until_s else  # moving without a heading:
                    "accel: held while moving before the heading is known"  # a turn would tilt what the
                    if self.awaiting_heading and self.yaw_gsf.moving else None)  # bank levels its force with
            prep = prepare_accel(self._accel_lp.copy(), float(norm(self._gyro_lp)), float(norm(self._gyro_rate_lp)),
                                 self._recent("gps_p", "gps_v", "flow"), hold, self.cfg)
            t_s = s.t_s
            self._event(lambda: self.accel.fuse(self.filt, prep, t_s))

    def _lowpass(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        k = min(1.0, dt / self.cfg.accel_lowpass_tau_s)
        if self._accel_lp is None:
            self._accel_lp = accel.copy()
            self._gyro_lp = gyro.copy()
            self._lowpass_state = (self._accel_lp, self._gyro_lp, self._gyro_rate_lp)
            return
        lowpass_step(self._accel_lp, self._gyro_lp, self._gyro_rate_lp, gyro, accel, k, dt)

    def _event(self, fn) -> None:
        """Apply a measurement update now and remember it for GPS replays."""
        fn()
        self._housekeeping()
        self._buffer.attach(fn)

    def _housekeeping(self, code: int | None = None) -> None:
        """Divergence check and bias limits after every step (4.4); ``code``: the step's ``HEALTH_*``."""
        f = self.filt
        a_lim, g_lim = self._bias_limits
        if code is None:
            code = f.health(a_lim, g_lim)
        if code == HEALTH_NONFINITE:
            self.resets += 1
            self.fault_flags |= health.FAULT_NONFINITE_RESET
            f.x = self._last_good_x.copy()
            set_covariance15(f, self._P0.copy())
            self._buffer.clear()
            return
        if code == HEALTH_BIAS_LIMIT:
            x = f.x.copy()
            x[st.BA] = np.clip(x[st.BA], -a_lim, a_lim)
            x[st.BG] = np.clip(x[st.BG], -g_lim, g_lim)
            f.x = x
            self.fault_flags |= health.FAULT_BIAS_LIMIT
        self._last_good_x = f.x

    def _align_step(self, s: ImuSample) -> None:
        a = self.alignment.step(s, self.origin is not None)
        if a is None:
            return
        self._P0 = a.P0_15
        a_lim = max(self.cfg.accel_bias_limit_mps2, 1.5 * float(np.max(np.abs(a.x[st.BA]))))  # room for a scale error
        self._bias_limits = (a_lim, self.cfg.gyro_bias_limit_rad_s)
        P = to_mode(a.P0_15, a.x[st.QUAT], self.mode)
        if self.kind == "srcdkf":
            self.filt = InsSrcdkf(a.x, P, self.mode, downdate=self.cfg.srcdkf_update == "downdate")
        else:
            self.filt = InsEkf(a.x, P, self.mode)
        self.mag.field_ref_ned_gauss = a.field_ref_ned_gauss
        self.awaiting_heading = not a.heading_known
        self.yaw_gsf = None if a.heading_known else YawGsf(self.cfg)
        self.t_s = s.t_s
        self.baro.on_alignment()
        self._last_good_x = self.filt.x

    # ------------------------------------------------------------ dispatch to the sources
    def _on_mag(self, s: MagSample) -> None:
        if self.mag.field_ref_ned_gauss is None:  # not aligned yet, or aligned tilt-only (no compass then)
            if self.filt is None:
                self.alignment.add_mag(s)
            return
        full = self.mag.full_vector(self.filt.x, self._accel_lp, self._gyro_lp)
        prep = self.mag.prepare(s, full)
        t_s = s.t_s
        self._event(lambda: self.mag.fuse(self.filt, prep, t_s))
        yaw = self.mag.yaw_reset_due(s.t_s, full, None if self.yaw_gsf is None else self.yaw_gsf.heading_rad())
        if self.mag.status.rejected if self.yaw_gsf is None else self.mag.status.fused:  # runs until fused again
            self.yaw_gsf = YawGsf(self.cfg) if self.yaw_gsf is None else None
        if yaw is not None:  # persistent heading rejection, GPS velocity agrees: trust the magnetometer (4.5)
            self.reset_yaw(yaw, 3.0 * self.cfg.heading_noise_rad)
            self.mag.on_yaw_reset()

    def _on_baro(self, s: BaroSample) -> None:
        if self.filt is None:
            self.baro.add_before_alignment(s.alt_m)
            return
        prep = self.baro.prepare(s.alt_m, float(self.filt.x[st.I_POS + 2]))
        self._event(lambda: self.baro.fuse(self.filt, prep, s.t_s))
        self.baro.learn_datum(s.alt_m, -float(self.filt.x[st.I_POS + 2]),
                              self._recent("gps_p"))

    def _on_flow(self, s: FlowSample) -> None:
        if self.filt is None:
            return
        prep = self.flow.prepare(self.filt, s, self.range.valid_since(s.t_s, self.cfg.range_max_age_s))
        self._event(lambda: self.flow.fuse(self.filt, prep, s.t_s))

    def _on_gps(self, s: GpsSample) -> None:
        g = self.gps
        if not g.continuing_conditions_passing(s):
            return
        if g.origin is None:
            if g.starting_conditions_passing():
                declination_rad = g.set_origin(s)
                if self.filt is None:
                    self.alignment.declination_rad = declination_rad
                else:
                    vel = np.asarray(s.vel_ned_mps, float)
                    self._after_reset(g.reset(self.filt, np.zeros(3), vel, s, self.t_s, "origin set after alignment"))
            return
        if self.filt is None:
            return
        if self.yaw_gsf is not None:
            self.yaw_gsf.add_gps(s.t_pps_s, s.vel_ned_mps, max(s.sacc_mps, self.cfg.gps_vel_noise_min_mps))
        obs = g.observe(s)
        if self.awaiting_heading:  # aligned tilt-only: the fix waits for the GPS-velocity heading
            delta_down_m = self.yaw_gsf.heading_reset(self.filt, g, obs, s, self.t_s)
            if delta_down_m is not None:
                self.awaiting_heading, self.yaw_gsf = False, None
                self._after_reset(delta_down_m)
            return
        lag = s.t_s - s.t_pps_s
        if lag > self.cfg.gps_max_delay_s:
            g.skip(obs, f"gps: latency {lag:.3f} s above gps_max_delay_s, dropped")
            return
        fuse = lambda: g.fuse(self.filt, obs, s.t_pps_s)  # noqa: E731
        if self.naive_gps or lag <= 0.0:
            self._event(fuse)
        else:
            n = self._buffer.fuse_delayed(s.t_pps_s, self.filt.restore, self._replay, fuse)
            if n < 0:
                g.skip(obs, "gps: older than the delay buffer, dropped")
                return
            self.replayed_windows += n
            self._housekeeping()
        if g.reset_due(s.t_s):
            self._after_reset(g.reset(self.filt, obs.pos_ned_m, obs.vel_ned_mps, s, self.t_s, "rejected too long"))
        elif g.height_reset_due(s.t_s, self.baro.agrees_against_estimate(obs.pos_ned_m[2], obs.pos_std_m[2])):
            self._after_reset(g.reset_height(self.filt, obs, s, self.t_s))

    def _after_reset(self, delta_down_m: float) -> None:
        """A GPS reset moved the height by ``delta_down_m``: the ground follows, the stored past is void."""
        self.range.on_height_reset(delta_down_m)
        self._buffer.clear()

    def _replay(self, slots: list[Slot]) -> None:
        """Re-run the time updates of stored windows (``delay.replay_windows``)."""
        replay_windows(self.filt, slots, self.noise, self.cfg.gps_replay_window_s)

    def _recent(self, *names: str) -> bool:
        """Any of these sources fused within ``no_aid_timeout_s``."""
        return any(self.t_s - self.aid[n].t_last_fuse_s <= self.cfg.no_aid_timeout_s for n in names)
