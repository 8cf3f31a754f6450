"""runs.parquet: rewritten whole as rows arrive, refused to another campaign, resumed by run."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from vehicle_sim.campaign import spec
from vehicle_sim.campaign.results import RUNS_FILE, ResultsError, ResultStore, is_timing


@pytest.fixture
def campaign():
    return spec.load("smoke")


def _row(run, kind, **extra):
    return {"run": run, "estimator": kind, "error": None, "estimation.horizontal_rmse_m": 0.5 + run} | extra


def test_rows_are_written_as_they_come_and_resume_keeps_only_whole_runs(campaign, tmp_path):
    store = ResultStore(tmp_path, campaign, resume=False)
    store.add([_row(0, "srcdkf", **{"nees.full": [1.0, 2.0]}), _row(0, "ekf")])
    store.flush()
    assert pq.read_table(tmp_path / RUNS_FILE).num_rows == 2
    store.add([_row(1, "srcdkf")])  # half a run (a driver killed between two rows)
    store.add([{"run": 2, "estimator": "srcdkf", "error": "boom"}, {"run": 2, "estimator": "ekf", "error": "boom"}])
    store.flush()
    assert not (tmp_path / (RUNS_FILE + ".tmp")).exists()
    with pytest.raises(ResultsError, match="--resume"):
        ResultStore(tmp_path, campaign, resume=False)
    again = ResultStore(tmp_path, campaign, resume=True)
    assert again.done() == {0, 2}  # a failed run is done: it would fail the same way
    assert sorted((r["run"], r["estimator"]) for r in again.rows) == [(0, "ekf"), (0, "srcdkf"), (2, "ekf"), (2, "srcdkf")]
    r0 = next(r for r in again.rows if r["run"] == 0 and r["estimator"] == "srcdkf")
    assert r0["nees.full"] == [1.0, 2.0] and r0["estimation.horizontal_rmse_m"] == 0.5
    assert next(r for r in again.rows if r["run"] == 2)["estimation.horizontal_rmse_m"] is None


def test_resume_refuses_another_campaigns_results(campaign, tmp_path):
    store = ResultStore(tmp_path, campaign, resume=False)
    store.add([_row(0, "srcdkf"), _row(0, "ekf")])
    store.flush()
    with pytest.raises(ResultsError, match="same campaign file"):
        ResultStore(tmp_path, spec.load("loop"), resume=True)
    (tmp_path / RUNS_FILE).write_bytes(b"not parquet")
    with pytest.raises(ResultsError, match="cannot read"):
        ResultStore(tmp_path, campaign, resume=True)


def test_timing_columns_are_the_ones_the_issue_names():
    for c in ("wall_s", "realtime_factor", "estimator_cost_us.time_update_median", "update_cpu_s"):
        assert is_timing(c)
    for c in ("estimation.horizontal_rmse_m", "run", "param.wind_speed_mps", "sim_duration_s"):
        assert not is_timing(c)
