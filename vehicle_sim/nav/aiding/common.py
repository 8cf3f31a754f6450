"""The aid-source status record and the shared innovation-and-gate step (docs/estimator.md 4.1).

Every source in ``aiding/`` runs the same skeleton: validity -> innovation and
gate -> fuse / reject / reset with a one-line reason, and returns an
``AidStatus`` (the PX4 ``EstimatorAidSource`` shape).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import GATE_BELOW_NOISE, GATE_FUSE, GATE_NONFINITE, GRAVITY_MPS2, UpdateCandidate, norm


@dataclass(frozen=True, slots=True)
class AidStatus:
    """One aiding source's latest verdict.

    Attributes:
        observation: what was measured, in the model's units (ny,).
        observation_var: its variance (ny,).
        innovation: measurement minus prediction (ny,).
        innovation_var: innovation variance, diag P_yy (ny,).
        test_ratio: nu^2 / (gate^2 * innovation_var) per component (> 1 rejects).
        fused: the update was applied.
        rejected: the gate refused it.
        t_last_fuse_s: time of the last fusion, s (-inf if never).
        reason: one line saying why it was fused, rejected or skipped.
        nis: normalised innovation squared of the whole vector.
    """

    observation: np.ndarray
    observation_var: np.ndarray
    innovation: np.ndarray
    innovation_var: np.ndarray
    test_ratio: np.ndarray
    fused: bool
    rejected: bool
    t_last_fuse_s: float
    reason: str
    nis: float = float("nan")

    @property
    def max_ratio(self) -> float:
        """sqrt of the largest component test ratio: the ESTIMATOR_STATUS form."""
        return float(np.sqrt(np.max(self.test_ratio))) if self.test_ratio.size else 0.0


def never_status(ny: int, reason: str = "no data yet") -> AidStatus:
    """The status of a source that has not produced anything yet."""
    z = np.zeros(ny)
    return AidStatus(z, z, z, z, z, False, False, float("-inf"), reason)


def skipped(prev: AidStatus, y: np.ndarray, var: np.ndarray, reason: str) -> AidStatus:
    """A measurement not tried (invalid or not applicable); innovations unknown."""
    z = np.zeros(len(y))
    return AidStatus(y, var, z, z, z, False, False, prev.t_last_fuse_s, reason)


def test_ratios(c: UpdateCandidate, gate_sigma: float) -> np.ndarray:
    """Component test ratios nu^2 / (gate^2 S_ii)."""
    return c.innovation**2 / (gate_sigma**2 * np.maximum(c.innovation_var, 1e-300))


def finish(
    c: UpdateCandidate, y: np.ndarray, var: np.ndarray, tr: np.ndarray, fuse: bool, t_s: float,
    prev: AidStatus, reason: str,
) -> AidStatus:
    """Build the status of a tried measurement."""
    t_last = t_s if fuse else prev.t_last_fuse_s
    return AidStatus(y, var, c.innovation, c.innovation_var, tr, fuse, not fuse, t_last, reason, c.nis)


def try_fuse(
    filt, sensor: int, y: np.ndarray, sigma: np.ndarray, par: np.ndarray, gate_sigma: float,
    t_s: float, prev: AidStatus, name: str, var: np.ndarray | None = None,
    gain_map: np.ndarray | None = None,
) -> AidStatus:
    """Innovation and gate, then fuse or reject (the shared middle of every source).

    Args:
        filt: the core filter (``InsSrcdkf`` or ``InsEkf``).
        sensor: ``ins.SENSOR_*`` model. y: measurement. sigma: its 1-sigma noise.
        par: model parameters. gate_sigma: gate in standard deviations.
        t_s: time of validity, s. prev: the source's previous status. name: for the reason.
        var: ``sigma * sigma`` when the caller already has it (replays reuse it).
        gain_map: (n, n) map of the gain, K' = G K, for states (or directions) the update must not move.

    Returns:
        The new status; the filter holds the posterior iff ``fused``.
    """
    if var is None:
        var = sigma * sigma
    nu, ivar, nis, tr, verdict = filt.gated_update(sensor, y, sigma, par, var, gate_sigma, gain_map)
    if verdict == GATE_FUSE:
        return AidStatus(y, var, nu, ivar, tr, True, False, t_s, name + ": fused", nis)
    if verdict == GATE_NONFINITE:
        reason = f"{name}: non-finite update skipped"
    elif verdict == GATE_BELOW_NOISE:
        reason = f"{name}: innovation variance below noise, skipped"
    else:
        reason = f"{name}: rejected, test ratio {np.max(tr):.2f} > 1"
    return AidStatus(y, var, nu, ivar, tr, False, True, prev.t_last_fuse_s, reason, nis)


def on_ground(x: np.ndarray, accel_lp_mps2: np.ndarray, gyro_lp_rad_s: np.ndarray, gyro_tol_rad_s: float) -> bool:
    """Stationary and within 0.5 m of the alignment height: on the ground (3-axis mag, bias learning).

    Args:
        x: the nominal state. accel_lp_mps2, gyro_lp_rad_s: the low-passed IMU signals.
        gyro_tol_rad_s: largest |rate| (gyro bias removed) still at rest.
    """
    return (abs(float(x[st.I_POS + 2])) < 0.5
            and abs(float(norm(accel_lp_mps2)) - GRAVITY_MPS2) < 0.2
            and float(norm(gyro_lp_rad_s - x[st.BG])) < gyro_tol_rad_s
            and float(norm(x[st.VEL])) < 0.3)


class AidingSource:
    """A source that owns its ``AidStatus``, kept in the estimator's shared table under ``name``.

    The table (``Estimator.aid``) is one dict for the estimator's whole life, so
    anyone holding it (the simulation's recorder) sees each new verdict.

    Args:
        name: its key in the table. board: the table. cfg: tuning.
    """

    def __init__(self, name: str, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        self.name = name
        self.cfg = cfg
        self._board = board

    @property
    def status(self) -> AidStatus:
        """The latest verdict."""
        return self._board[self.name]

    @status.setter
    def status(self, value: AidStatus) -> None:
        self._board[self.name] = value
