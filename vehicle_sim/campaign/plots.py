"""The campaign's PNGs (matplotlib, imported here only), from its rows and summary.

- ``error_cdf.png``: the empirical CDF over runs of each headline error, one
  line per estimator, the requirement limit marked;
- ``<figure>_vs_<parameter>.png``: the headline figure (the first requirement
  the scenario scores) against the sampled parameter that moves it most (the
  largest |Spearman rank correlation|);
- ``<campaign>_<estimator>_mc_nees.png``: the NEES averaged over the runs in
  its chi-square band (`vehicle_sim.evaluation.plots.write_mc_nees`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import stats

from vehicle_sim.campaign.spec import Campaign
from vehicle_sim.campaign.summary import REQUIREMENTS, nees_series
from vehicle_sim.evaluation import monte_carlo
from vehicle_sim.evaluation import plots as eval_plots

#: Headline errors of the CDF figure: column -> (axis label, requirement limit or None).
CDF_FIGURES: dict[str, tuple[str, float | None]] = {
    "hover_true.max_horizontal_m": ("hover max horizontal, true (m)", REQUIREMENTS["hover_3m"][1]),
    "mission.max_track_deviation_true_m": ("max track deviation, true (m)", REQUIREMENTS["waypoint_5m"][1]),
    "estimation.horizontal_rmse_m": ("horizontal position RMSE (m)", None),
    "estimation.max_attitude_error_deg": ("max attitude error (°)", None),
}

#: Per-estimator line styles and markers: paired filters often overlap, so the second stays visible.
_LINES = ("-", "--", ":", "-.")
_MARKERS = ("o", "x", "+", "^")


def _column(rows: Sequence[dict], name: str) -> np.ndarray:
    return np.array([float(r[name]) for r in rows if isinstance(r.get(name), (int, float)) and not isinstance(r.get(name), bool)])


def strongest_parameter(rows: Sequence[dict], figure: str) -> tuple[str, float] | None:
    """The sampled parameter with the largest |Spearman rho| against `figure`, and rho (None if none varies)."""
    best: tuple[str, float] | None = None
    params = [k for k in (rows[0] if rows else {}) if k.startswith("param.")]
    for p in params:
        pairs = np.array([(r[p], r[figure]) for r in rows if isinstance(r.get(figure), (int, float))
                          and not isinstance(r.get(figure), bool) and np.isfinite(r[figure])])
        if len(pairs) < 3 or np.ptp(pairs[:, 0]) == 0 or np.ptp(pairs[:, 1]) == 0:
            continue
        rho = float(stats.spearmanr(pairs[:, 0], pairs[:, 1]).statistic)
        if np.isfinite(rho) and (best is None or abs(rho) > abs(best[1])):
            best = (p, rho)
    return best


def write_all(rows: Sequence[dict], summary: dict, campaign: Campaign, out_dir: str | Path) -> list[Path]:
    """Write every figure the rows allow; returns the files written (none without matplotlib: a note on stderr).

    Args:
        rows: the campaign's rows (`ResultStore.rows`).
        summary: its `summary.summarise` object (the estimators flown).
        campaign: the campaign (names the files).
        out_dir: where to write.
    """
    try:
        eval_plots.require_matplotlib()
    except RuntimeError as exc:
        print(f"campaign: no figures: {exc}", file=sys.stderr)
        return []
    from matplotlib.figure import Figure

    out = Path(out_dir)
    flown = {kind: [r for r in rows if r["estimator"] == kind and r.get("error") is None]
             for kind in summary["estimators"]}
    everything = [r for kind_rows in flown.values() for r in kind_rows]
    written: list[Path] = []
    present = [c for c in CDF_FIGURES if len(_column(everything, c))]
    if present:
        fig = Figure(figsize=(5.0 * len(present), 4.0), layout="constrained")
        for ax, col in zip(fig.subplots(1, len(present), squeeze=False)[0], present):
            label, limit = CDF_FIGURES[col]
            for (kind, kind_rows), style in zip(flown.items(), _LINES):
                v = np.sort(_column(kind_rows, col))
                if len(v):
                    ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", linestyle=style,
                            label=f"{kind} ({len(v)} runs)")
            if limit is not None:
                ax.axvline(limit, color="k", linestyle="--", linewidth=1, label=f"requirement < {limit:g}")
            ax.set_xlabel(label)
            ax.set_ylabel("fraction of runs")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"campaign {campaign.name}: error CDFs")
        written.append(out / "error_cdf.png")
        fig.savefig(written[-1], dpi=110)
    headline = present[0] if present else None
    strongest = strongest_parameter(everything, headline) if headline else None
    if headline and strongest:
        param, rho = strongest
        fig = Figure(figsize=(6.5, 4.5), layout="constrained")
        ax = fig.subplots()
        for (kind, kind_rows), marker in zip(flown.items(), _MARKERS):
            pts = [(r[param], r[headline]) for r in kind_rows if isinstance(r.get(headline), (int, float))]
            if pts:
                x, y = np.array(pts).T
                ax.scatter(x, y, s=16, alpha=0.7, marker=marker, label=kind)
        ax.set_xlabel(param.removeprefix("param."))
        ax.set_ylabel(CDF_FIGURES[headline][0])
        ax.set_title(f"{campaign.name}: the parameter that moves it most (Spearman ρ = {rho:.2f})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        written.append(out / f"{headline.split('.')[-1]}_vs_{param.removeprefix('param.')}.png")
        fig.savefig(written[-1], dpi=110)
    for kind, kind_rows in flown.items():
        series = nees_series(kind_rows)
        if series:
            path = eval_plots.write_mc_nees(monte_carlo.average(series), len(series), f"{campaign.name}_{kind}", out)
            if path:
                written.append(path)
    return written
