"""``DIR/summary.json``: the campaign's statistics, from its rows alone (so ``--resume`` recomputes them).

Per estimator: every numeric figure's mean / std / p5 / p50 / p95 / max over
the runs that flew, the fraction of them meeting each requirement
(`REQUIREMENTS`), and the NEES averaged over the runs against its chi-square
band (`monte_carlo.nees_summary`). Across estimators: the paired difference
SR-CDKF - EKF of each figure over the runs both flew, with a 95 % confidence
interval and p-value from the paired t-test (the same sensor streams make the
pairs; the test is on the mean difference).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

from vehicle_sim.campaign.spec import Campaign
from vehicle_sim.evaluation import monte_carlo

#: Requirement name -> (figures that must all be below the limit, the limit).
REQUIREMENTS: dict[str, tuple[tuple[str, ...], float]] = {
    "hover_3m": (("hover_true.max_horizontal_m",), 3.0),
    "waypoint_5m": (("mission.max_track_deviation_true_m",), 5.0),
    "attitude_3deg": (tuple(f"estimation.attitude_rmse_deg.{a}" for a in ("roll", "pitch", "yaw")), 3.0),
}
#: Confidence level of the paired interval.
CI_LEVEL = 0.95
#: Columns that are bookkeeping, not figures of the flight.
_NOT_FIGURES = {"run", "seed"}


def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def figure_columns(rows: Sequence[dict]) -> list[str]:
    """The numeric figure columns of the flown rows (booleans count as 0 / 1; parameters excluded)."""
    cols: dict[str, None] = {}
    for row in rows:
        for k, v in row.items():
            if k not in _NOT_FIGURES and not k.startswith(("param.", "nees.")) and (_number(v) or isinstance(v, bool)):
                cols[k] = None
    return list(cols)


def describe(values: np.ndarray) -> dict:
    """mean, std (sample), p5, p50, p95, max and the count of `values`."""
    p5, p50, p95 = np.percentile(values, [5, 50, 95])
    return {"mean": _finite(values.mean()), "std": _finite(values.std(ddof=1)) if len(values) > 1 else None,
            "p5": _finite(p5), "p50": _finite(p50), "p95": _finite(p95), "max": _finite(values.max()),
            "runs": len(values)}


def _values(rows: Sequence[dict], column: str) -> np.ndarray:
    return np.array([float(r[column]) for r in rows if _number(r.get(column)) or isinstance(r.get(column), bool)])


def requirements(rows: Sequence[dict]) -> dict:
    """Each requirement the rows have figures for: its figures, limit, runs scored and pass fraction."""
    out = {}
    for name, (columns, limit) in REQUIREMENTS.items():
        scored = [r for r in rows if all(_number(r.get(c)) for c in columns)]
        if scored:
            passed = sum(all(r[c] < limit for c in columns) for r in scored)
            out[name] = {"figures": list(columns), "limit": limit, "runs": len(scored),
                         "pass_fraction": passed / len(scored)}
    return out


def nees_series(rows: Sequence[dict]) -> list[monte_carlo.NeesSeries]:
    """The stored NEES of each row that has epochs (the ``nees.*`` columns, see `task.nees_columns`)."""
    return [monte_carlo.NeesSeries(np.array(r["nees.t_s"]), np.array(r["nees.full"]),
                                   {k: np.array(r[f"nees.{k}"]) for k in monte_carlo.BLOCKS})
            for r in rows if r.get("nees.t_s")]


def nees(rows: Sequence[dict]) -> dict | None:
    """The Monte-Carlo NEES of the flown rows (None when none has NEES epochs)."""
    series = nees_series(rows)
    return monte_carlo.nees_summary(series) if series else None


def paired(a_rows: Sequence[dict], b_rows: Sequence[dict], columns: Sequence[str]) -> dict:
    """Per figure: mean of a - b over the runs both have, its CI_LEVEL interval, the paired t-test p-value."""
    b_by_run = {int(r["run"]): r for r in b_rows}
    out = {}
    for c in columns:
        pairs = [(float(r[c]), float(b_by_run[int(r["run"])][c])) for r in a_rows
                 if int(r["run"]) in b_by_run and _number(r.get(c)) and _number(b_by_run[int(r["run"])].get(c))]
        if len(pairs) < 2:
            continue
        d = np.array([x - y for x, y in pairs])
        sd = d.std(ddof=1)
        half = float(stats.t.ppf(0.5 + CI_LEVEL / 2, len(d) - 1) * sd / math.sqrt(len(d)))
        p = float(stats.ttest_rel([x for x, _ in pairs], [y for _, y in pairs]).pvalue) if sd > 0 else None
        out[c] = {"mean": _finite(d.mean()), "ci": [_finite(d.mean() - half), _finite(d.mean() + half)],
                  "p_value": p if p is None or math.isfinite(p) else None, "runs": len(d)}
    return out


def summarise(rows: Sequence[dict], campaign: Campaign, runs_asked: int) -> dict:
    """The ``summary.json`` object of a campaign's rows."""
    by_kind: dict[str, dict] = {}
    flown: dict[str, list[dict]] = {}
    for kind, mode in campaign.estimators:
        mine = [r for r in rows if r["estimator"] == kind]
        ok = [r for r in mine if r.get("error") is None]
        flown[kind] = ok
        by_kind[kind] = {
            "attitude_mode": mode,
            "runs": len(ok),
            "failed": len(mine) - len(ok),
            "figures": {c: describe(_values(ok, c)) for c in figure_columns(ok)},
            "requirements": requirements(ok),
            "nees_monte_carlo": nees(ok),
        }
    out = {"campaign": campaign.name, "description": campaign.description, "source": campaign.source,
           "seed": campaign.seed, "runs_asked": runs_asked, "runs_recorded": len({int(r["run"]) for r in rows}),
           "estimators": by_kind}
    if "srcdkf" in flown and "ekf" in flown:
        columns = [c for c in figure_columns(flown["srcdkf"]) if c in set(figure_columns(flown["ekf"]))]
        out["paired_srcdkf_minus_ekf"] = {"ci_level": CI_LEVEL, "test": "paired t-test",
                                          "figures": paired(flown["srcdkf"], flown["ekf"], columns)}
    return out
