"""The campaign end to end on LocalClusters: the table, the summary, determinism across worker counts, resume.

One 4-run campaign of the smoke file cut to 10 simulated seconds is flown
twice: on the engine's own 2-worker LocalCluster in one go, and on a running
1-worker cluster reached by address (as ``--scheduler``), interrupted (Ctrl-C,
as KeyboardInterrupt) after its first run and resumed.
"""

from __future__ import annotations

import json
import math

import pyarrow.parquet as pq
import pytest

from vehicle_sim.campaign import engine, spec
from vehicle_sim.campaign.results import RUNS_FILE, ResultsError, is_timing

RUNS = 4
#: One xdist worker flies the module: its tests share the 2-worker campaign.
pytestmark = pytest.mark.xdist_group("campaign")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    text = (spec.CAMPAIGN_DIR / "smoke.toml").read_text().replace("duration_s = 20.0", "duration_s = 10.0")
    path = tmp_path_factory.mktemp("campaign") / "smoke10.toml"
    path.write_text(text)
    return spec.load(path)


@pytest.fixture(scope="module")
def two_workers(campaign, tmp_path_factory):
    out = tmp_path_factory.mktemp("two")
    outcome = engine.run_campaign(campaign, RUNS, out, workers=2, plots_wanted=False)
    return out, outcome


def _rows(out):
    return pq.read_table(out / RUNS_FILE).to_pylist()


def _same(a, b):
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def test_two_worker_campaign_writes_the_table_and_the_summary(campaign, two_workers):
    out, outcome = two_workers
    assert not outcome.interrupted and outcome.failed == 0
    assert sorted(outcome.submitted) == list(range(RUNS))
    rows = _rows(out)
    assert sorted((r["run"], r["estimator"]) for r in rows) == [(i, k) for i in range(RUNS) for k in ("ekf", "srcdkf")]
    for r in rows:
        assert r["error"] is None and r["wall_s"] > 0 and r["sim_duration_s"] == pytest.approx(10.0, abs=0.1)
        assert math.isfinite(r["estimation.horizontal_rmse_m"]) and len(r["nees.full"]) >= 3
        # The sampled parameters are those of run i, whoever flew it; both estimators share the seed.
        assert r["param.wind_speed_mps"] == dict(campaign.run_spec(r["run"]).params)["wind_speed_mps"]
    by_run = {}
    for r in rows:
        by_run.setdefault(r["run"], set()).add(r["seed"])
    assert all(len(seeds) == 1 for seeds in by_run.values()) and len(set().union(*by_run.values())) == RUNS
    summary = json.loads((out / engine.SUMMARY_FILE).read_text())
    assert summary == outcome.summary and summary["runs_recorded"] == RUNS
    for kind in ("srcdkf", "ekf"):
        s = summary["estimators"][kind]
        assert s["runs"] == RUNS and s["failed"] == 0
        fig = s["figures"]["estimation.horizontal_rmse_m"]
        values = sorted(r["estimation.horizontal_rmse_m"] for r in rows if r["estimator"] == kind)
        assert fig["max"] == values[-1] and fig["mean"] == pytest.approx(sum(values) / RUNS)
        assert fig["p5"] <= fig["p50"] <= fig["p95"] <= fig["max"]
        assert 0.0 <= s["requirements"]["attitude_3deg"]["pass_fraction"] <= 1.0
        assert s["nees_monte_carlo"]["runs"] == RUNS and s["nees_monte_carlo"]["nees_mc_mean"] > 0
    d = summary["paired_srcdkf_minus_ekf"]["figures"]["estimation.horizontal_rmse_m"]
    diffs = [a["estimation.horizontal_rmse_m"] - b["estimation.horizontal_rmse_m"]
             for a in rows if a["estimator"] == "srcdkf" for b in rows if b["estimator"] == "ekf" and b["run"] == a["run"]]
    assert d["runs"] == RUNS and d["mean"] == pytest.approx(sum(diffs) / RUNS)
    assert d["ci"][0] <= d["mean"] <= d["ci"][1]


def test_one_worker_interrupted_and_resumed_flies_each_run_once_and_matches_two_workers(campaign, two_workers, tmp_path):
    def stop(run):
        raise KeyboardInterrupt

    # A running 1-worker cluster reached by address, as with --scheduler (one start for both calls).
    with engine.local_cluster(1) as cluster:
        address = cluster.scheduler_address
        first = engine.run_campaign(campaign, RUNS, tmp_path, address, plots_wanted=False, on_result=stop)
        assert first.interrupted and first.summary is None
        kept = {(r["run"], r["estimator"]): r["wall_s"] for r in _rows(tmp_path)}
        assert len(kept) == 2  # the one finished run, both estimators
        with pytest.raises(ResultsError, match="--resume"):
            engine.run_campaign(campaign, RUNS, tmp_path, address, plots_wanted=False)
        second = engine.run_campaign(campaign, RUNS, tmp_path, address, resume=True, plots_wanted=False)
    assert not second.interrupted
    done_first = {run for run, _ in kept}
    assert set(second.submitted) == set(range(RUNS)) - done_first
    rows = _rows(tmp_path)
    assert sorted((r["run"], r["estimator"]) for r in rows) == [(i, k) for i in range(RUNS) for k in ("ekf", "srcdkf")]
    assert all(r["wall_s"] == kept[(r["run"], r["estimator"])] for r in rows if (r["run"], r["estimator"]) in kept)
    # Bit-identical to the 2-worker campaign but for the timing columns, in any order.
    other = {(r["run"], r["estimator"]): r for r in _rows(two_workers[0])}
    for r in rows:
        o = other[(r["run"], r["estimator"])]
        assert set(r) == set(o)
        differ = [k for k in r if not is_timing(k) and not _same(r[k], o[k])]
        assert differ == [], f"run {r['run']} {r['estimator']} differs in {differ}"
