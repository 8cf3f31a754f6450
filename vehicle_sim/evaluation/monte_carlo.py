"""Monte-Carlo summary of `vehicle-sim eval --seeds`: averaged NEES and the spread over seeds.

One run tells little about filter consistency: a single NEES epoch is a
chi2(n) draw, so docs/estimator.md 4.2 averages it over M runs and asks the
average to stay inside ``[chi2_Mn(0.025) / M, chi2_Mn(0.975) / M]``, which
narrows as M grows. Epochs are aligned by index (the recorder samples at a
fixed rate from alignment) over the length every run has. The headline
figures of the per-seed reports are summarised as mean / min / max.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from vehicle_sim.evaluation import metrics
from vehicle_sim.evaluation.recorder import Recording
from vehicle_sim.evaluation.report import estimation_errors
from vehicle_sim.nav import state as st

#: Error-state blocks scored on their own: JSON name -> slice of the 15-state error.
BLOCKS: dict[str, slice] = {"position": st.E_POS, "velocity": st.E_VEL, "attitude": st.E_ATT}
#: Degrees of freedom of the whole error and of each block.
FULL_DOF = st.N_ERR15
BLOCK_DOF = 3
#: Two-sided probability of the consistency band.
BAND_LEVEL = 0.95

#: Headline figures summarised across seeds: JSON name -> path into the per-seed report.
ACROSS_SEEDS: dict[str, tuple[str, ...]] = {
    "horizontal_rmse_m": ("estimation", "horizontal_rmse_m"),
    "velocity_rmse_mps": ("estimation", "velocity_rmse_mps"),
    "attitude_rmse_deg": ("estimation", "attitude_rmse_deg"),
    "hover_true_max_horizontal_m": ("hover_true", "max_horizontal_m"),
    "mean_track_deviation_m": ("mission", "mean_track_deviation_m"),
    "mean_track_deviation_true_m": ("mission", "mean_track_deviation_true_m"),
    "waypoints_reached": ("mission", "waypoints_reached"),
    "landed": ("mission", "landed"),
}


@dataclass(frozen=True, slots=True)
class NeesSeries:
    """NEES per epoch of one run, or its average over runs (K epochs).

    Attributes:
        t_s: (K,) epoch times, s (for an average, the mean over the runs).
        full: (K,) NEES of the 15-state error.
        blocks: block name (`BLOCKS`) -> (K,) NEES of that 3-state block.
    """

    t_s: np.ndarray
    full: np.ndarray
    blocks: dict[str, np.ndarray]


def nees_series(rec: Recording) -> NeesSeries:
    """The NEES of a recording, whole error and per block (each block against its own covariance)."""
    e = estimation_errors(rec)
    if not len(e.t_s):
        return NeesSeries(e.t_s, np.zeros(0), {name: np.zeros(0) for name in BLOCKS})
    return NeesSeries(
        t_s=e.t_s,
        full=metrics.nees(e.err15, e.P15),
        blocks={name: metrics.nees(e.err15[:, s], e.P15[:, s, s]) for name, s in BLOCKS.items()},
    )


def average(series: Sequence[NeesSeries]) -> NeesSeries:
    """The M-run average per epoch over the first K epochs, K the shortest run's length.

    Raises:
        ValueError: no series given.
    """
    if not series:
        raise ValueError("averaging NEES needs at least one run")
    k = min(len(s.t_s) for s in series)
    return NeesSeries(
        t_s=np.mean([s.t_s[:k] for s in series], axis=0),
        full=np.mean([s.full[:k] for s in series], axis=0),
        blocks={name: np.mean([s.blocks[name][:k] for s in series], axis=0) for name in BLOCKS},
    )


def epoch_time_spread_s(series: Sequence[NeesSeries]) -> float:
    """The largest difference between the runs' times at one aligned epoch, s (0 with < 1 common epoch)."""
    k = min(len(s.t_s) for s in series)
    if k == 0:
        return 0.0
    t = np.array([s.t_s[:k] for s in series])
    return float(np.max(t.max(axis=0) - t.min(axis=0)))


def mc_band(runs: int, dof: int) -> tuple[float, float]:
    """The two-sided 95 % band of an M-run averaged chi2(dof) NEES (docs/estimator.md 4.2).

    Raises:
        ValueError: runs or dof below 1.
    """
    if runs < 1 or dof < 1:
        raise ValueError(f"the NEES band needs runs >= 1 and dof >= 1, got runs={runs}, dof={dof}")
    tail = (1.0 - BAND_LEVEL) / 2.0
    return float(chi2.ppf(tail, runs * dof) / runs), float(chi2.ppf(1.0 - tail, runs * dof) / runs)


def band_fraction(nees: np.ndarray, band: tuple[float, float]) -> float | None:
    """Fraction of epochs strictly inside `band` (None without epochs)."""
    if not len(nees):
        return None
    return float(np.mean((nees > band[0]) & (nees < band[1])))


def _finite_or_none(v: float) -> float | None:
    return v if math.isfinite(v) else None


def _mean_or_none(a: np.ndarray) -> float | None:
    return _finite_or_none(float(np.mean(a))) if len(a) else None


def _lookup(rep: dict, path: tuple[str, ...]) -> object:
    v: object = rep
    for key in path:
        v = v.get(key) if isinstance(v, dict) else None
    return v


def across_seeds(reports: Sequence[dict]) -> dict:
    """Mean / min / max over the runs of each `ACROSS_SEEDS` figure the scenario has.

    A figure is left out when no run has it; otherwise ``runs`` says how many
    did. Per-axis figures give per-axis lists; ``landed`` counts as 0 / 1, so
    its mean is the fraction of runs that landed.
    """
    out: dict = {}
    for name, path in ACROSS_SEEDS.items():
        values = [_lookup(r, path) for r in reports]
        have = [v for v in values if v is not None and not (isinstance(v, list) and None in v)]
        if not have:
            continue
        a = np.array(have, dtype=float)
        stats = {"mean": a.mean(axis=0), "min": a.min(axis=0), "max": a.max(axis=0)}
        out[name] = {k: v.tolist() if a.ndim > 1 else float(v) for k, v in stats.items()} | {"runs": len(have)}
    return out


def summarise(series: Sequence[NeesSeries], reports: Sequence[dict]) -> dict:
    """The ``monte_carlo`` object of one estimator over its M runs.

    Args:
        series: each run's NEES, in seed order.
        reports: each run's report (`report.score`), same order.

    Raises:
        ValueError: no runs, or a different number of series and reports.
    """
    if not series or len(series) != len(reports):
        raise ValueError(f"a Monte-Carlo summary needs one NEES series per report, got {len(series)} and {len(reports)}")
    return {
        "estimator": reports[0]["estimator"],
        "attitude_mode": reports[0]["attitude_mode"],
        "seeds": [int(r["seed"]) for r in reports],
    } | nees_summary(series) | {"across_seeds": across_seeds(reports)}


def nees_summary(series: Sequence[NeesSeries]) -> dict:
    """The averaged NEES of M runs against its chi-square band, whole error and per block.

    Raises:
        ValueError: no series given.
    """
    m = len(series)
    avg = average(series)
    band = mc_band(m, FULL_DOF)
    block_band = mc_band(m, BLOCK_DOF)
    return {
        "runs": m,
        "epochs": len(avg.t_s),
        "epoch_time_spread_s": epoch_time_spread_s(series),
        "nees_dof": FULL_DOF,
        "nees_mc_mean": _mean_or_none(avg.full),
        "nees_mc_band": list(band),
        "nees_mc_band_fraction": band_fraction(avg.full, band),
        "nees_mc_block_dof": BLOCK_DOF,
        "nees_mc_block_mean": {name: _mean_or_none(v) for name, v in avg.blocks.items()},
        "nees_mc_block_band": list(block_band),
        "nees_mc_block_band_fraction": {name: band_fraction(v, block_band) for name, v in avg.blocks.items()},
    }


def seeds_text(seeds: Sequence[int]) -> str:
    """Seeds written compactly, consecutive ones as ranges: (0, 1, 2, 5) -> "0-2,5"."""
    parts: list[str] = []
    i = 0
    while i < len(seeds):
        j = i
        while j + 1 < len(seeds) and seeds[j + 1] == seeds[j] + 1:
            j += 1
        parts.append(str(seeds[i]) if i == j else f"{seeds[i]}-{seeds[j]}")
        i = j + 1
    return ",".join(parts)


#: (label, ACROSS_SEEDS name, axis or None) for the printed spread table.
_SPREAD_ROWS: tuple[tuple[str, str, int | None], ...] = (
    ("horizontal RMSE (m)", "horizontal_rmse_m", None),
    ("velocity RMSE N (m/s)", "velocity_rmse_mps", 0),
    ("velocity RMSE E (m/s)", "velocity_rmse_mps", 1),
    ("velocity RMSE D (m/s)", "velocity_rmse_mps", 2),
    ("attitude RMSE roll (°)", "attitude_rmse_deg", 0),
    ("attitude RMSE pitch (°)", "attitude_rmse_deg", 1),
    ("attitude RMSE yaw (°)", "attitude_rmse_deg", 2),
    ("hover max horizontal (m), true", "hover_true_max_horizontal_m", None),
    ("mean track deviation (m), nav", "mean_track_deviation_m", None),
    ("mean track deviation (m), true", "mean_track_deviation_true_m", None),
    ("waypoints reached", "waypoints_reached", None),
    ("landed (fraction of runs)", "landed", None),
)


def _cell(v: float | None) -> str:
    return "–" if v is None else f"{v:.3g}"


def _columns(header: list[str], rows: list[list[str]]) -> list[str]:
    """Aligned lines: the header, a rule, the rows (first column left, numbers right)."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    rule = ["-" * w for w in widths]
    return ["  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(r))
            for r in [header, rule, *rows]]


def format_table(summaries: Sequence[dict], scenario: str, description: str) -> str:
    """The spread over seeds (mean / min / max per estimator) and the averaged NEES, as text."""
    heads = [s["estimator"] + ("" if s["attitude_mode"] == "error15" else f"/{s['attitude_mode']}") for s in summaries]
    first = summaries[0]
    out = [f"vehicle-sim eval {scenario}, seeds {seeds_text(first['seeds'])} ({first['runs']} runs): {description}"]
    spread: list[list[str]] = []
    for label, name, axis in _SPREAD_ROWS:
        cells = []
        for s in summaries:
            fig = s["across_seeds"].get(name)
            for k in ("mean", "min", "max"):
                cells.append(_cell(None if fig is None else fig[k] if axis is None else fig[k][axis]))
        if any(c != "–" for c in cells):
            spread.append([label, *cells])
    out += _columns(["figure", *(f"{h} {k}" for h in heads for k in ("mean", "min", "max"))], spread)
    lo, hi = first["nees_mc_band"]
    blo, bhi = first["nees_mc_block_band"]
    out.append(f"NEES averaged over the {first['runs']} runs per epoch; 95 % band "
               f"[{lo:.2f}, {hi:.2f}] for {FULL_DOF} states, [{blo:.2f}, {bhi:.2f}] for each 3-state block")
    nees = [["epochs averaged (shortest run)", *(str(s["epochs"]) for s in summaries)],
            [f"NEES mean ({FULL_DOF} if consistent)", *(_cell(s["nees_mc_mean"]) for s in summaries)],
            ["epochs inside the band", *(_cell(s["nees_mc_band_fraction"]) for s in summaries)]]
    for name in BLOCKS:
        nees.append([f"{name} NEES mean ({BLOCK_DOF})", *(_cell(s["nees_mc_block_mean"][name]) for s in summaries)])
        nees.append([f"{name} epochs inside the band",
                     *(_cell(s["nees_mc_block_band_fraction"][name]) for s in summaries)])
    out += _columns(["figure", *heads], nees)
    return "\n".join(out)
