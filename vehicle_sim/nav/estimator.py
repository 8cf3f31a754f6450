"""The navigation estimator the flight computer calls: samples in, NavSolution out.

``Estimator.handle(sample)`` takes any ``vehicle_sim.samples.Sample``:

1. garbage (non-finite, out-of-range, time going backwards) is refused at the
   door and counted in ``refused``;
2. until aligned, samples feed the static alignment (roll/pitch from the mean
   specific force, yaw from the mean field, gyro bias from the mean rate, 4.6);
   the NED origin is the first GPS fix passing ``gps_origin_checks`` checks;
3. then each IMU window runs the time update and each other sample its aiding
   source (``aiding/``), asynchronously, in arrival order (1.7); GPS goes through
   the delay buffer (``delay.py``) unless ``naive_gps``.

The core filter is the SR-CDKF (``kind="srcdkf"``) or the EKF baseline
(``kind="ekf"``), on the attitude mode ``"error15"`` (default) or ``"additive16"``.
Divergence (a non-finite state or factor) restores the last good state with the
initial covariance, raises a fault flag and counts a reset: NaN never leaves.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav import health
from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding import gps as gps_aid
from vehicle_sim.nav.aiding.accel import fuse_prepared_accel, prepare_accel
from vehicle_sim.nav.aiding.baro import fuse_prepared_baro, prepare_baro, updated_offset_m
from vehicle_sim.nav.aiding.common import AidStatus, never_status, skipped
from vehicle_sim.nav.aiding.flow import fuse_prepared_flow, prepare_flow
from vehicle_sim.nav.aiding.mag import fuse_prepared_mag, prepare_mag, tilt_compensated_heading_rad
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.datum import datum_covariance15, gps_bias_drift_m_rthz, gps_datum_variances_m2
from vehicle_sim.nav.delay import DelayBuffer, Slot
from vehicle_sim.nav.ekf import InsEkf
from vehicle_sim.nav.ins import (
    GRAVITY_MPS2, HEALTH_BIAS_LIMIT, HEALTH_NONFINITE, InsSrcdkf, lowpass_step, merge_windows, norm, quat_to_dcm,
    quat_to_euler,
)
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.quat import quat_from_euler
from vehicle_sim.samples import BaroSample, BatterySample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

_FILTERS = {"srcdkf": InsSrcdkf, "ekf": InsEkf}


def _ro(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def _finite(*values: float) -> bool:
    for v in values:
        if not math.isfinite(float(v)):
            return False
    return True


def _finite_vec(v: np.ndarray | None, shape: tuple[int, ...], bound: float) -> bool:
    """Shape, numeric dtype, and every element finite with |e| < bound."""
    if v is None:
        return True
    a = v if type(v) is np.ndarray else np.asarray(v)
    if a.shape != shape or a.dtype.kind not in "fiu":
        return False
    for e in a.tolist():
        if not abs(e) < bound:  # also False for NaN and inf
            return False
    return True


def solution_validity(fault_flags, age_gps_p_s, age_gps_v_s, age_flow_s, age_baro_s, valid_timeout_s: float):
    """The four validity flags of a `NavSolution`, from how long ago each source fused.

    The one statement of the rule: `Estimator.solution` applies it to scalars and
    batch recorders (the log replay) to whole columns of equal-shape arrays.

    Returns:
        (attitude_valid, velocity_valid, pos_horiz_valid, pos_vert_valid).
    """
    T = valid_timeout_s
    gps_p, gps_v, flow, baro = age_gps_p_s <= T, age_gps_v_s <= T, age_flow_s <= T, age_baro_s <= T
    return (fault_flags & health.FAULT_NONFINITE_RESET) == 0, gps_v | flow, gps_p | flow, gps_p | baro


def position_accuracy_m(pos_variances):
    """1-sigma horizontal and vertical accuracy from the N, E, D variances (..., 3), m."""
    pv = np.asarray(pos_variances, dtype=float)
    if pv.ndim == 1:  # one epoch (the live solution): plain floats
        n, e, d = pv.tolist()
        return math.sqrt(max(n, e)), math.sqrt(d)
    return np.sqrt(np.maximum(pv[..., 0], pv[..., 1])), np.sqrt(pv[..., 2])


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
        self.cfg = config or NavConfig()
        self.naive_gps = naive_gps or not self.cfg.gps_delay_compensation
        self._bias_limits = (self.cfg.accel_bias_limit_mps2, self.cfg.gyro_bias_limit_rad_s)
        self.filt: InsSrcdkf | InsEkf | None = None
        self.t_s = 0.0
        self.refused: dict[str, int] = {}
        self.resets = 0
        self.fault_flags = 0
        self.origin: geodesy.Home | None = None
        self.replayed_windows = 0
        self._origin_passes = 0
        self._buffer = DelayBuffer(self.cfg.buffer_slots)
        self._align_imu: deque[ImuSample] = deque()
        self._align_mag: deque[MagSample] = deque()
        self._align_baro: list[float] = []
        self._t_first_imu: float | None = None
        self._last_imu_t: float | None = None
        self._field_ref_ned: np.ndarray | None = None
        self._declination_rad = self.cfg.declination_default_rad
        self._baro_offset_m = float("nan")
        self._ground_down_m = float("nan")  # the ground under the range finder, nav-frame down, m
        self._ground_var_m2 = 0.0
        self._t_ground_s = 0.0
        self._range: RangeSample | None = None
        self._gyro_hist: deque[tuple[float, np.ndarray]] = deque(maxlen=64)  # raw rates, for a flow sensor without gyro
        self._accel_lp: np.ndarray | None = None
        self._gyro_lp = np.zeros(3)
        self._gyro_rate_lp = np.zeros(3)
        self._lowpass_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # set by the first IMU sample
        self._impact_until_s = -math.inf
        lo, hi = GRAVITY_MPS2 - self.cfg.accel_impact_mps2, GRAVITY_MPS2 + self.cfg.accel_impact_mps2
        self._impact_band_m2s4 = (max(lo, 0.0) ** 2, hi * hi)  # |f|^2 outside it: an impact
        self._last_ordinary_accel = np.array([0.0, 0.0, -GRAVITY_MPS2])
        self._next_accel_t = 0.0
        self._sq_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._last_good_x: np.ndarray | None = None
        self._P0: np.ndarray | None = None
        self._gps_reject_since: float | None = None
        self._heading_reject_since: float | None = None
        self._solution: NavSolution | None = None  # built on demand, dropped on every change
        self._gps_datum_var_m2 = gps_datum_variances_m2(self.cfg)
        self.aid: dict[str, AidStatus] = {
            "gps_p": never_status(3), "gps_v": never_status(3), "mag": never_status(1),
            "baro": never_status(1), "flow": never_status(2), "accel": never_status(3),
            "hagl": never_status(1),
        }

    # ------------------------------------------------------------ public API
    @property
    def aligned(self) -> bool:
        """True once the static alignment has initialised the filter."""
        return self.filt is not None

    def handle(self, sample: object) -> None:
        """Take one sensor sample of any type; refuse and count garbage."""
        reason = self._refusal(sample)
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
            self._on_range(sample)

    def solution(self) -> NavSolution:
        """The current estimate (all validity flags False before alignment)."""
        o = self.origin
        olat, olon, oalt = (o.lat_deg, o.lon_deg, o.alt_amsl_m) if o else (None, None, None)
        if self.filt is None:
            z = _ro(np.zeros(3))
            return NavSolution(self.t_s, z, z, _ro(np.array([1.0, 0, 0, 0])), z, z, float("inf"),
                               float("inf"), False, False, False, False, olat, olon, oalt)
        if self._solution is not None:
            return self._solution
        x = _ro(self.filt.x)
        pv = self.pos_variances_m2()
        q = self.filt.x[st.QUAT] / norm(self.filt.x[st.QUAT])
        q.setflags(write=False)
        t, aid = self.t_s, self.aid
        h_acc, v_acc = position_accuracy_m(pv)
        att_ok, vel_ok, pos_h_ok, pos_v_ok = solution_validity(
            self.fault_flags, t - aid["gps_p"].t_last_fuse_s, t - aid["gps_v"].t_last_fuse_s,
            t - aid["flow"].t_last_fuse_s, t - aid["baro"].t_last_fuse_s, self.cfg.valid_timeout_s)
        self._solution = NavSolution(
            t_s=self.t_s,
            pos_ned_m=x[st.POS],
            vel_ned_mps=x[st.VEL],
            q_wxyz=q,
            gyro_bias_rad_s=x[st.BG],
            accel_bias_mps2=x[st.BA],
            pos_horiz_accuracy_m=float(h_acc),
            pos_vert_accuracy_m=float(v_acc),
            attitude_valid=bool(att_ok),
            velocity_valid=bool(vel_ok),
            pos_horiz_valid=bool(pos_h_ok),
            pos_vert_valid=bool(pos_v_ok),
            origin_lat_deg=olat,
            origin_lon_deg=olon,
            origin_alt_m=oalt,
        )
        return self._solution

    def pos_variances_m2(self) -> np.ndarray:
        """N, E, D position variances against truth: the filter's plus the GPS datum's, m^2 (3,)."""
        return self.filt.pos_variances() + self._gps_datum_var_m2

    def status(self) -> health.EstimatorHealth:
        """The ESTIMATOR_STATUS-shaped health summary."""
        P = self.covariance() if self.filt is not None else np.full((st.N_ERR15,) * 2, np.inf)
        return health.summarise(self.t_s, self._flags(), self.aid, P[st.E_POS, st.E_POS], self.fault_flags,
                                self.resets, sum(self.refused.values()))

    def covariance(self) -> np.ndarray:
        """Error-state covariance in the error15 layout (15, 15): p, v, dtheta, b_a, b_g.

        The filter's covariance plus the datum errors it runs relative to (``datum.py``),
        so it describes the error against truth.
        """
        P = self._covariance15()
        return P + datum_covariance15(self.cfg, self.filt.x[st.QUAT], self._field_ref_ned)

    def _covariance15(self) -> np.ndarray:
        """The filter's own covariance in the error15 layout (what resets edit).

        In additive16 the quaternion block is mapped with P_theta = 4 Xi^T P_q Xi (2.2).
        """
        if self.filt is None:
            raise RuntimeError("estimator not aligned yet")
        P = self.filt.covariance()
        if self.mode == st.MODE_ERROR15:
            return P
        T = _map15_to16(self.filt.x[st.QUAT])
        # P_theta = 4 Xi^T P_q Xi: the pseudo-inverse of 1/2 Xi is 2 Xi^T for unit q.
        Tinv = T.T.copy()
        Tinv[st.E_ATT, st.QUAT] *= 4.0
        return Tinv @ P @ Tinv.T

    def reset_yaw(self, yaw_rad: float, yaw_std_rad: float) -> None:
        """Set the yaw (keeping roll/pitch) and its 1-sigma, e.g. after a heading failure."""
        if self.filt is None:
            raise RuntimeError("estimator not aligned yet")
        self._solution = None
        roll, pitch, _ = quat_to_euler(self.filt.x[st.QUAT])
        x = self.filt.x.copy()
        x[st.QUAT] = quat_from_euler(roll, pitch, yaw_rad)
        self.filt.x = x
        P = self._covariance15()
        ia = st.IE_ATT + 2
        P[ia, :] = 0.0
        P[:, ia] = 0.0
        P[ia, ia] = yaw_std_rad**2
        self._set_cov15(P)
        self._buffer.clear()

    # ------------------------------------------------------------ the door
    def _refusal(self, s: object) -> str | None:
        if isinstance(s, ImuSample):
            if not (_finite(s.t_s, s.dt_s, s.temperature_c) and 0.0 < s.dt_s <= 0.1):
                return "imu: bad time or window"
            if not (_finite_vec(s.gyro_rad_s, (3,), 50.0) and _finite_vec(s.accel_mps2, (3,), 250.0)):
                return "imu: non-finite or out-of-range vector"
            if self._last_imu_t is not None and s.t_s <= self._last_imu_t:
                return "imu: time not increasing"
            return None
        if isinstance(s, MagSample):
            ok = _finite(s.t_s) and _finite_vec(s.field_body_gauss, (3,), 4.0)
            return None if ok else "mag: non-finite or out-of-range field"
        if isinstance(s, GpsSample):
            ok = (_finite(s.t_s, s.t_pps_s, s.lat_deg, s.lon_deg, s.alt_amsl_m, s.eph_m, s.epv_m, s.sacc_mps)
                  and -90.0 <= s.lat_deg <= 90.0 and -180.0 <= s.lon_deg <= 360.0
                  and -1000.0 < s.alt_amsl_m < 20000.0 and _finite_vec(s.vel_ned_mps, (3,), 150.0)
                  and 0.0 <= s.eph_m < 1e4 and 0.0 <= s.epv_m < 1e4 and 0.0 <= s.sacc_mps < 1e3
                  and s.t_pps_s <= s.t_s + 1e-6)
            return None if ok else "gps: non-finite or out-of-range fix"
        if isinstance(s, BaroSample):
            ok = _finite(s.t_s, s.alt_m) and -1000.0 < s.alt_m < 20000.0
            return None if ok else "baro: non-finite or out-of-range altitude"
        if isinstance(s, FlowSample):
            ok = (_finite(s.t_s, s.integration_time_s, s.distance_m) and 0.0 < s.integration_time_s <= 1.0
                  and _finite_vec(s.integrated_flow_rad, (2,), 100.0)
                  and _finite_vec(s.integrated_gyro_rad, (3,), 100.0) and abs(s.distance_m) < 1e4)
            return None if ok else "flow: non-finite or out-of-range values"
        if isinstance(s, RangeSample):
            ok = _finite(s.t_s, s.distance_m, s.min_distance_m, s.max_distance_m) and abs(s.distance_m) < 1e4
            return None if ok else "range: non-finite or out-of-range distance"
        return None if isinstance(s, BatterySample) else f"unknown sample type {type(s).__name__}"

    # ------------------------------------------------------------ IMU
    def _noise(self, dt: float) -> tuple[np.ndarray, np.ndarray, int]:
        cached = self._sq_cache.get(dt)
        if cached is not None:
            return cached
        c = self.cfg
        sigma = np.concatenate([np.full(3, c.accel_noise_mps2_rthz), np.full(3, c.gyro_noise_rad_s_rthz)])
        sigma = sigma / math.sqrt(dt)
        n = st.n_err(self.mode)
        blocks = st.err_blocks(self.mode)
        cols = [(blocks["ba"].start + i, c.accel_bias_rw_mps3_rthz * math.sqrt(dt)) for i in range(3)]
        cols += [(blocks["bg"].start + i, c.gyro_bias_rw_rad_s2_rthz * math.sqrt(dt)) for i in range(3)]
        rt = math.sqrt(dt)
        # The GPS bias drift is a horizontal position random walk relative to the datum.
        pos_rw_h = math.hypot(c.pos_rw_horiz_m_rthz, gps_bias_drift_m_rthz(c.gps_pos_bias_std_horiz_m,
                                                                           c.gps_pos_bias_tau_s))
        cols += [(blocks["pos"].start + i, pos_rw_h * rt) for i in range(2)]
        cols += [(blocks["pos"].start + 2, c.pos_rw_vert_m_rthz * rt)]
        Sq_cols = [(row, s) for row, s in cols if s > 0.0]
        Sq = np.zeros((n, len(Sq_cols) + 1))
        for j, (row, s) in enumerate(Sq_cols):
            Sq[row, j] = s
        # Yaw random walk: the body-frame vector whose rotation is about NED down.
        yaw_col = np.zeros(n)
        yaw_col[blocks["att"].start + 2] = 1.0  # additive16: replaced per step in _step_noise
        Sq[:, -1] = c.yaw_rw_rad_rthz * rt * yaw_col
        if self.mode == st.MODE_ADDITIVE16:
            extra = np.zeros((n, 4))
            extra[st.QUAT, :] = c.quat_noise_additive16 * np.eye(4)
            Sq = np.hstack([Sq, extra])
        if len(self._sq_cache) > 16:
            self._sq_cache.clear()
        self._sq_cache[dt] = (sigma, Sq, len(Sq_cols))
        return sigma, Sq, len(Sq_cols)

    def _step_noise(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """IMU noise and additive process-noise factor of one window at the current state."""
        sigma, Sq, i_yaw = self._noise(dt)
        if self.mode == st.MODE_ADDITIVE16:
            q = self.filt.x[st.QUAT] / norm(self.filt.x[st.QUAT])
            Sq[st.QUAT, i_yaw] = 0.5 * _xi(q)[:, 2] * self.cfg.yaw_rw_rad_rthz * math.sqrt(dt)
        return sigma, Sq

    def _on_imu(self, s: ImuSample) -> None:
        self._last_imu_t = s.t_s
        if self._t_first_imu is None:
            self._t_first_imu = s.t_s
        gyro = np.asarray(s.gyro_rad_s, dtype=float)
        accel = np.asarray(s.accel_mps2, dtype=float)
        if self.filt is None:
            self._lowpass(gyro, accel, s.dt_s)
            self._align_step(s)
            return
        self.t_s = s.t_s
        dt = s.dt_s
        sigma, Sq = self._step_noise(dt)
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
        self._buffer.push(s.t_s, gyro, accel, dt, self.filt.snapshot(), accel_noise)
        self._gyro_hist.append((s.t_s, gyro))
        if s.t_s >= self._next_accel_t:
            self._next_accel_t = s.t_s + self.cfg.accel_period_s
            prep = prepare_accel(self._accel_lp.copy(), float(norm(self._gyro_lp)),
                                 float(norm(self._gyro_rate_lp)), self._horizontally_aided(),
                                 s.t_s < self._impact_until_s, self.cfg)
            t_s = s.t_s
            self._event(lambda: self._fuse_accel(prep, t_s))

    def _lowpass(self, gyro: np.ndarray, accel: np.ndarray, dt: float) -> None:
        k = min(1.0, dt / self.cfg.accel_lowpass_tau_s)
        if self._accel_lp is None:
            self._accel_lp = accel.copy()
            self._gyro_lp = gyro.copy()
            self._lowpass_state = (self._accel_lp, self._gyro_lp, self._gyro_rate_lp)
            return
        lowpass_step(self._accel_lp, self._gyro_lp, self._gyro_rate_lp, gyro, accel, k, dt)

    def _fuse_accel(self, prep, t_s: float) -> None:
        self.aid["accel"] = fuse_prepared_accel(self.filt, prep, self.cfg, t_s, self.aid["accel"])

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
            self._set_cov15(self._P0.copy())
            self._buffer.clear()
            return
        if code == HEALTH_BIAS_LIMIT:
            x = f.x.copy()
            x[st.BA] = np.clip(x[st.BA], -a_lim, a_lim)
            x[st.BG] = np.clip(x[st.BG], -g_lim, g_lim)
            f.x = x
            self.fault_flags |= health.FAULT_BIAS_LIMIT
        self._last_good_x = f.x

    def _set_cov15(self, P15: np.ndarray) -> None:
        """Set the filter covariance from an error15-layout matrix."""
        P15 = 0.5 * (P15 + P15.T)
        if self.mode == st.MODE_ERROR15:
            self.filt.set_covariance(P15)
            return
        T = _map15_to16(self.filt.x[st.QUAT])
        self.filt.set_covariance(T @ P15 @ T.T + 1e-12 * np.eye(st.N_STATES))

    # ------------------------------------------------------------ alignment
    def _align_step(self, s: ImuSample) -> None:
        c = self.cfg
        self._align_imu.append(s)
        while self._align_imu and self._align_imu[0].t_s < s.t_s - c.align_time_s:
            self._align_imu.popleft()
        still = (abs(float(norm(s.accel_mps2)) - GRAVITY_MPS2) < c.align_accel_tol_mps2
                 and float(norm(s.gyro_rad_s)) < c.align_gyro_tol_rad_s)
        if not still:
            self._align_imu.clear()
            return
        span = self._align_imu[-1].t_s - self._align_imu[0].t_s + self._align_imu[0].dt_s
        mags = [m for m in self._align_mag if m.t_s >= self._align_imu[0].t_s - c.align_time_s]
        waited = s.t_s - self._t_first_imu >= c.align_wait_origin_s
        if span + 1e-9 < c.align_time_s or len(mags) < 3 or (self.origin is None and not waited):
            return
        f = np.mean([m.accel_mps2 for m in self._align_imu], axis=0)
        w = np.mean([m.gyro_rad_s for m in self._align_imu], axis=0)
        mb = np.mean([m.field_body_gauss for m in mags], axis=0)
        roll = math.atan2(-f[1], -f[2])
        pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
        yaw = tilt_compensated_heading_rad(mb, roll, pitch, self._declination_rad)
        x = np.zeros(st.N_STATES)
        x[st.QUAT] = quat_from_euler(roll, pitch, yaw)
        x[st.BG] = w
        R = np.empty((3, 3))
        quat_to_dcm(x[st.QUAT], R)
        self._field_ref_ned = R @ mb
        self._P0 = np.diag(np.concatenate([
            np.full(3, c.init_pos_std_m), np.full(3, c.init_vel_std_mps),
            [c.init_tilt_std_rad, c.init_tilt_std_rad, c.init_yaw_std_rad],
            np.full(3, c.init_accel_bias_std_mps2), np.full(3, c.init_gyro_bias_std_rad_s),
        ]) ** 2)
        P = self._P0
        if self.mode == st.MODE_ADDITIVE16:
            T = _map15_to16(x[st.QUAT])
            P = T @ P @ T.T + 1e-12 * np.eye(st.N_STATES)
        if self.kind == "srcdkf":
            self.filt = InsSrcdkf(x, P, self.mode, downdate=c.srcdkf_update == "downdate")
        else:
            self.filt = InsEkf(x, P, self.mode)
        self.t_s = s.t_s
        if self._align_baro:
            self._baro_offset_m = float(np.mean(self._align_baro[-50:]))
        self._last_good_x = self.filt.x
        self._align_imu.clear()
        self._align_mag.clear()

    # ------------------------------------------------------------ sources
    def _on_mag(self, s: MagSample) -> None:
        if self.filt is None:
            self._align_mag.append(s)
            while len(self._align_mag) > 500:
                self._align_mag.popleft()
            return
        full = self.cfg.mag_mode == "3axis" or (self.cfg.mag_mode == "auto" and self._on_ground())
        prep = prepare_mag(np.asarray(s.field_body_gauss, dtype=float), self._field_ref_ned, full, self.cfg)
        t_s = s.t_s
        self._event(lambda: self._fuse_mag(prep, t_s))
        m = self.aid["mag"]
        if not full and m.rejected and m.innovation.size == 1:
            if self._heading_reject_since is None:
                self._heading_reject_since = s.t_s
            elif s.t_s - self._heading_reject_since > self.cfg.mag_reset_after_s:
                # Persistent heading rejection: trust the magnetometer again (4.5).
                self.reset_yaw(float(m.observation[0]), 3.0 * self.cfg.heading_noise_rad)
                self.aid["mag"] = skipped(m, m.observation, m.observation_var, "heading: yaw reset to magnetometer")
                self._heading_reject_since = None
        else:
            self._heading_reject_since = None

    def _fuse_mag(self, prep: tuple, t_s: float) -> None:
        self.aid["mag"] = fuse_prepared_mag(self.filt, prep, self.cfg, t_s, self.aid["mag"])

    def _on_ground(self) -> bool:
        """Stationary and within 0.5 m of the alignment height: where 3-axis mag is safe."""
        return abs(float(self.filt.x[st.I_POS + 2])) < 0.5 and self._stationary()

    def _stationary(self) -> bool:
        c = self.cfg
        return (abs(float(norm(self._accel_lp)) - GRAVITY_MPS2) < 0.2
                and float(norm(self._gyro_lp - self.filt.x[st.BG])) < c.align_gyro_tol_rad_s
                and float(norm(self.filt.x[st.VEL])) < 0.3)

    def _on_baro(self, s: BaroSample) -> None:
        if self.filt is None:
            self._align_baro.append(s.alt_m)
            del self._align_baro[:-100]
            return
        if not math.isfinite(self._baro_offset_m):
            self._baro_offset_m = s.alt_m + float(self.filt.x[st.I_POS + 2])
        alt = s.alt_m
        prep = prepare_baro(alt, self.cfg)
        t_s = s.t_s
        self._event(lambda: self._fuse_baro(prep, t_s))
        if self._recent(("gps_p",), self.cfg.no_aid_timeout_s):
            self._baro_offset_m = updated_offset_m(self._baro_offset_m, alt, -float(self.filt.x[st.I_POS + 2]),
                                                   0.02, self.cfg)

    def _fuse_baro(self, prep: tuple[np.ndarray, np.ndarray, np.ndarray], t_s: float) -> None:
        self.aid["baro"] = fuse_prepared_baro(self.filt, *prep, self._baro_offset_m, self.cfg, t_s,
                                              self.aid["baro"])

    def _on_range(self, s: RangeSample) -> None:
        """Check the range against the height above the tracked ground (monitor only: hagl).

        The ground's down position is a one-state random walk (``hagl_ground_rw_m_rthz``)
        updated by every range that passes the gate, so a slow drift of the frame's
        vertical datum is absorbed and a range glitch or a step in the ground stands out.
        A step that stays is accepted once the ground's variance has grown to cover it.
        """
        self._range = s
        if self.filt is None or not s.valid:
            return
        roll, pitch, _ = quat_to_euler(self.filt.x[st.QUAT])
        cos_tilt = max(math.cos(roll) * math.cos(pitch), 0.3)
        down = float(self.filt.x[st.I_POS + 2])
        c = self.cfg
        sig = c.range_noise_m + c.range_noise_frac * s.distance_m
        if not math.isfinite(self._ground_down_m):
            self._ground_down_m, self._ground_var_m2 = down + s.distance_m * cos_tilt, sig**2
        else:
            self._ground_var_m2 += c.hagl_ground_rw_m_rthz**2 * max(s.t_s - self._t_ground_s, 0.0)
        self._t_ground_s = s.t_s
        pred = (self._ground_down_m - down) / cos_tilt
        ivar = (float(self.filt.pos_variances()[2]) + self._ground_var_m2) / cos_tilt**2 + sig**2
        nu = s.distance_m - pred
        tr = np.array([nu * nu / (c.hagl_gate_sigma**2 * ivar)])
        rejected = bool(tr[0] > 1.0)
        if not rejected:  # scalar Kalman update of the ground, measured through H = 1/cos_tilt
            k = self._ground_var_m2 / cos_tilt / ivar
            self._ground_down_m += k * nu
            self._ground_var_m2 *= 1.0 - k / cos_tilt
        self.aid["hagl"] = AidStatus(np.array([s.distance_m]), np.array([sig**2]), np.array([nu]),
                                     np.array([ivar]), tr, False, rejected, s.t_s,
                                     "hagl: range checked against height (monitor only)")

    def _on_flow(self, s: FlowSample) -> None:
        if self.filt is None:
            return
        T = s.integration_time_s
        rate = np.asarray(s.integrated_flow_rad, dtype=float) / T
        if s.integrated_gyro_rad is not None:
            body = np.asarray(s.integrated_gyro_rad, dtype=float)[:2] / T
        else:
            ws = [g for t, g in self._gyro_hist if s.t_s - T - 1e-9 <= t <= s.t_s + 1e-9]
            body = (np.mean(ws, axis=0) - self.filt.x[st.BG])[:2] if ws else np.zeros(2)
        rng = s.distance_m
        if rng < 0.0:
            r = self._range
            ok = r is not None and r.valid and s.t_s - r.t_s <= self.cfg.range_max_age_s
            rng = r.distance_m if ok else float("nan")
        roll, pitch, _ = quat_to_euler(self.filt.x[st.QUAT])
        tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
        prep = prepare_flow(rate, body, rng, s.quality, tilt, self.cfg)
        t_s = s.t_s
        self._event(lambda: self._fuse_flow(prep, t_s))

    def _fuse_flow(self, prep, t_s: float) -> None:
        self.aid["flow"] = fuse_prepared_flow(self.filt, prep, self.cfg, t_s, self.aid["flow"])

    def _on_gps(self, s: GpsSample) -> None:
        bad = gps_aid.quality_reason(s, self.cfg)
        if bad is not None:
            self._origin_passes = 0
            self.aid["gps_p"] = skipped(self.aid["gps_p"], np.zeros(3), np.zeros(3), bad)
            return
        if self.origin is None:
            self._origin_passes += 1
            if self._origin_passes < self.cfg.gps_origin_checks:
                return
            self.origin = geodesy.Home(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.cfg.field_date)
            field = geodesy.magnetic_field(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.cfg.field_date)
            if self.filt is None:
                self._declination_rad = math.radians(field.declination_deg)
            else:
                self._reset_to_gps(np.zeros(3), np.asarray(s.vel_ned_mps, float), s, "origin set after alignment")
            return
        if self.filt is None:
            return
        pos = geodesy.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.origin)
        obs = gps_aid.observation(s, pos, self.cfg)
        lag = s.t_s - s.t_pps_s
        if lag > self.cfg.gps_max_delay_s:
            self.aid["gps_p"] = skipped(self.aid["gps_p"], obs.pos_ned_m, obs.pos_std_m**2,
                                        f"gps: latency {lag:.3f} s above gps_max_delay_s, dropped")
            return
        fuse = lambda: self._fuse_gps(obs, s.t_pps_s)  # noqa: E731
        if self.naive_gps or lag <= 0.0:
            self._event(fuse)
        else:
            n = self._buffer.fuse_delayed(s.t_pps_s, self.filt.restore, self._replay, fuse)
            if n < 0:
                self.aid["gps_p"] = skipped(self.aid["gps_p"], obs.pos_ned_m, obs.pos_std_m**2,
                                            "gps: older than the delay buffer, dropped")
                return
            self.replayed_windows += n
            self._housekeeping()
        self._gps_glitch_check(obs, s)

    def _replay(self, slots: list[Slot]) -> None:
        """Re-run the time updates of stored windows (one compiled call), refreshing their snapshots.

        Consecutive windows are merged into one time update of at most
        ``gps_replay_window_s`` (``ins.merge_windows``); the slots inside a merge
        keep no snapshot.
        """
        impact = np.array([s.accel_noise is not None for s in slots])
        gyro, accel, dt, ends = merge_windows(
            np.array([s.gyro_rad_s for s in slots]), np.array([s.accel_mps2 for s in slots]),
            np.array([s.dt_s for s in slots]), self.cfg.gps_replay_window_s, impact)
        starts = [0, *ends.tolist()[:-1]]
        if self.mode == st.MODE_ADDITIVE16:  # its yaw noise column follows q step by step
            snaps = []
            for c in range(len(dt)):
                sigma, Sq = self._step_noise(float(dt[c]))
                self.filt.predict(gyro[c], accel[c], float(dt[c]), self._with_impact(sigma, slots[starts[c]]), Sq)
                snaps.append(self.filt.snapshot())
        else:
            noise = [self._noise(d) for d in dt.tolist()]
            sigmas = [n[0] for n in noise]
            if impact.any():
                sigmas = [self._with_impact(sig, slots[i]) for sig, i in zip(sigmas, starts)]
            snaps = self.filt.predict_run(gyro, accel, dt, np.array(sigmas), np.array([n[1] for n in noise]))
        start = 0
        for end, snap in zip(ends.tolist(), snaps):
            for slot in slots[start : end - 1]:
                slot.snap = None
            slots[end - 1].snap = snap
            start = end

    @staticmethod
    def _with_impact(sigma: np.ndarray, slot: Slot) -> np.ndarray:
        """The IMU noise of a replayed window: its own inflated accel noise if it was an impact."""
        if slot.accel_noise is None:
            return sigma
        return np.concatenate([slot.accel_noise, sigma[st.NOISE_GYRO]])

    def _fuse_gps(self, obs: gps_aid.GpsObservation, t_s: float) -> None:
        self.aid["gps_p"], self.aid["gps_v"] = gps_aid.fuse_gps(
            self.filt, obs, self.cfg, t_s, self.aid["gps_p"], self.aid["gps_v"])

    def _gps_glitch_check(self, obs: gps_aid.GpsObservation, s: GpsSample) -> None:
        if not self.aid["gps_p"].rejected:
            self._gps_reject_since = None
            return
        if self._gps_reject_since is None:
            self._gps_reject_since = s.t_s
        elif s.t_s - self._gps_reject_since > self.cfg.gps_reset_timeout_s:
            self._reset_to_gps(obs.pos_ned_m, obs.vel_ned_mps, s, "rejected too long")
            self._gps_reject_since = None

    def _reset_to_gps(self, pos: np.ndarray, vel: np.ndarray, s: GpsSample, why: str) -> None:
        """Reset position and velocity to a fix (4.5), propagated over its lag."""
        lag = max(0.0, self.t_s - s.t_pps_s)
        x = self.filt.x.copy()
        old_down = float(x[st.I_POS + 2])
        x[st.POS] = pos + vel * lag
        x[st.VEL] = vel
        self.filt.x = x
        if math.isfinite(self._baro_offset_m):
            self._baro_offset_m += float(x[st.I_POS + 2]) - old_down
        if math.isfinite(self._ground_down_m):
            self._ground_down_m += float(x[st.I_POS + 2]) - old_down
        P = self._covariance15()
        pv_rows = slice(st.E_POS.start, st.E_VEL.stop)
        P[pv_rows, :] = 0.0
        P[:, pv_rows] = 0.0
        ph = max(s.eph_m, self.cfg.gps_pos_noise_min_m)
        pv = max(s.epv_m, self.cfg.gps_pos_noise_min_m)
        sv = max(s.sacc_mps, self.cfg.gps_vel_noise_min_mps)
        P[pv_rows, pv_rows] = np.diag([ph, ph, pv, sv, sv, sv]) ** 2
        self._set_cov15(P)
        self._buffer.clear()
        self.aid["gps_p"] = skipped(self.aid["gps_p"], pos, np.array([ph, ph, pv]) ** 2, f"gps: reset ({why})")

    # ------------------------------------------------------------ flags
    def _recent(self, names: tuple[str, ...], timeout_s: float) -> bool:
        return any(self.t_s - self.aid[n].t_last_fuse_s <= timeout_s for n in names)

    def _horizontally_aided(self) -> bool:
        return self._recent(("gps_p", "gps_v", "flow"), self.cfg.no_aid_timeout_s)

    def _ages(self) -> dict[str, float]:
        """Time since each source last fused, s (inf if never)."""
        t = self.t_s
        return {name: t - a.t_last_fuse_s for name, a in self.aid.items()}

    def _flags(self) -> int:
        if self.filt is None:
            return 0
        c = self.cfg
        age = self._ages()
        no_aid, valid = c.no_aid_timeout_s, c.valid_timeout_s
        fl = health.FLAG_ATTITUDE if not (self.fault_flags & health.FAULT_NONFINITE_RESET) else 0
        if min(age["gps_v"], age["flow"]) <= no_aid:
            fl |= health.FLAG_VELOCITY_HORIZ
        if min(age["gps_v"], age["baro"]) <= no_aid:
            fl |= health.FLAG_VELOCITY_VERT
        if age["flow"] <= no_aid:
            fl |= health.FLAG_POS_HORIZ_REL | health.FLAG_PRED_POS_HORIZ_REL
        if age["gps_p"] <= valid:
            fl |= health.FLAG_POS_HORIZ_ABS | health.FLAG_PRED_POS_HORIZ_ABS
        if min(age["gps_p"], age["baro"]) <= valid:
            fl |= health.FLAG_POS_VERT_ABS
        if self._range is not None and self._range.valid and self.t_s - self._range.t_s < no_aid:
            fl |= health.FLAG_POS_VERT_AGL
        if min(age["gps_p"], age["gps_v"], age["flow"]) > no_aid:
            fl |= health.FLAG_CONST_POS_MODE
        if self.aid["gps_p"].rejected:
            fl |= health.FLAG_GPS_GLITCH
        if self.fault_flags & health.FAULT_BIAS_LIMIT:
            fl |= health.FLAG_ACCEL_ERROR
        return fl


def _map15_to16(q_wxyz: np.ndarray) -> np.ndarray:
    """(16, 15) map of an error15 perturbation to additive16: dq = 1/2 Xi(q) dtheta (2.2)."""
    q = q_wxyz / norm(q_wxyz)
    T = np.zeros((st.N_STATES, st.N_ERR15))
    for full, err in ((st.POS, st.E_POS), (st.VEL, st.E_VEL), (st.BA, st.E_BA), (st.BG, st.E_BG)):
        T[full, err] = np.eye(3)
    T[st.QUAT, st.E_ATT] = 0.5 * _xi(q)
    return T


def _xi(q: np.ndarray) -> np.ndarray:
    """Xi(q) (4, 3): q (x) [0, w] = Xi(q) w (2.2)."""
    w, x, y, z = q
    return np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
