"""summary.json from crafted rows: the statistics, the requirements, the paired difference and the NEES band."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from vehicle_sim.campaign import spec, summary
from vehicle_sim.evaluation import monte_carlo


def _rows():
    rng = np.random.default_rng(3)
    rows = []
    for i in range(12):
        ekf = 1.0 + rng.normal(0, 0.2)
        for kind, err in (("ekf", ekf), ("srcdkf", ekf - 0.1 + rng.normal(0, 0.05))):
            rows.append({"run": i, "estimator": kind, "error": None, "param.wind_speed_mps": float(i),
                         "estimation.horizontal_rmse_m": err, "mission.max_track_deviation_true_m": 4.0 + i / 5,
                         "mission.landed": i % 3 == 0, "nees.t_s": [0.0, 1.0, 2.0],
                         "nees.full": [15.0, 14.0, 16.0], "nees.position": [3.0] * 3, "nees.velocity": [3.0] * 3,
                         "nees.attitude": [3.0] * 3} | {f"estimation.attitude_rmse_deg.{a}": 1.0 for a in ("roll", "pitch")}
                        | {"estimation.attitude_rmse_deg.yaw": 3.5 if i == 0 else 1.0})
    rows.append({"run": 12, "estimator": "ekf", "error": "RuntimeError: lost worker"})
    rows.append({"run": 12, "estimator": "srcdkf", "error": "RuntimeError: lost worker"})
    return rows


def test_summary_statistics_requirements_pairs_and_nees():
    rows = _rows()
    s = summary.summarise(rows, spec.load("smoke"), runs_asked=13)
    assert s["runs_recorded"] == 13
    ekf = s["estimators"]["ekf"]
    assert ekf["runs"] == 12 and ekf["failed"] == 1
    v = np.array([r["estimation.horizontal_rmse_m"] for r in rows if r["estimator"] == "ekf" and not r["error"]])
    fig = ekf["figures"]["estimation.horizontal_rmse_m"]
    assert fig["mean"] == pytest.approx(v.mean()) and fig["std"] == pytest.approx(v.std(ddof=1))
    assert fig["p95"] == pytest.approx(np.percentile(v, 95)) and fig["max"] == v.max()
    assert ekf["figures"]["mission.landed"]["mean"] == pytest.approx(4 / 12)
    assert "param.wind_speed_mps" not in ekf["figures"] and "run" not in ekf["figures"]
    # 4.0 + i/5 < 5 for i < 5; attitude fails on run 0 (yaw 3.5 deg).
    assert ekf["requirements"]["waypoint_5m"]["pass_fraction"] == pytest.approx(5 / 12)
    assert ekf["requirements"]["attitude_3deg"]["pass_fraction"] == pytest.approx(11 / 12)
    assert "hover_3m" not in ekf["requirements"]
    nees = ekf["nees_monte_carlo"]
    assert nees["runs"] == 12 and nees["nees_mc_mean"] == pytest.approx(15.0)
    assert nees["nees_mc_band"] == pytest.approx(list(monte_carlo.mc_band(12, 15)))
    d = s["paired_srcdkf_minus_ekf"]["figures"]["estimation.horizontal_rmse_m"]
    a = np.array([r["estimation.horizontal_rmse_m"] for r in rows if r["estimator"] == "srcdkf" and not r["error"]])
    t = stats.ttest_rel(a, v)
    lo, hi = t.confidence_interval(0.95)
    assert d["runs"] == 12 and d["mean"] == pytest.approx((a - v).mean())
    assert d["ci"] == pytest.approx([lo, hi]) and d["p_value"] == pytest.approx(t.pvalue)
    assert d["ci"][1] < 0  # the crafted SR-CDKF is 0.1 m better: the interval excludes 0
