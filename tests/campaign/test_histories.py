"""`--histories`: one compressed .npz per run and estimator, written before the run's rows, resumable."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from vehicle_sim.campaign import engine, histories, spec
from vehicle_sim.campaign.results import RUNS_FILE

pytestmark = pytest.mark.xdist_group("campaign")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    text = (spec.CAMPAIGN_DIR / "smoke.toml").read_text().replace("duration_s = 20.0", "duration_s = 6.0")
    path = tmp_path_factory.mktemp("campaign") / "smoke6.toml"
    path.write_text(text)
    return spec.load(path)


def test_histories_are_kept_only_when_asked_and_resume_adds_the_missing_ones(campaign, tmp_path):
    def stop(run):
        raise KeyboardInterrupt

    with engine.local_cluster(1) as cluster:
        address = cluster.scheduler_address
        first = engine.run_campaign(campaign, 2, tmp_path, address, plots_wanted=False, on_result=stop)
        assert first.interrupted and not (tmp_path / histories.HISTORIES_DIR).exists()  # not asked: rows only
        kept = {(r["run"], r["estimator"]): r for r in pq.read_table(tmp_path / RUNS_FILE).to_pylist()}
        (done,) = {run for run, _ in kept}
        second = engine.run_campaign(campaign, 2, tmp_path, address, resume=True, plots_wanted=False,
                                     keep_histories=True)  # fmt: skip
    # The recorded run is flown again for its files alone: its rows stay as they were.
    assert sorted(second.submitted) == [0, 1] and not second.interrupted
    rows = pq.read_table(tmp_path / RUNS_FILE).to_pylist()
    assert len(rows) == 4 and all(r["wall_s"] == kept[(r["run"], r["estimator"])]["wall_s"]
                                  for r in rows if r["run"] == done)  # fmt: skip
    files = sorted(p.name for p in (tmp_path / histories.HISTORIES_DIR).iterdir())
    assert files == [f"run-00000{i}-{k}.npz" for i in (0, 1) for k in ("ekf", "srcdkf")]
    loaded = {(r["run"], r["estimator"]): np.load(histories.path(tmp_path, r["run"], r["estimator"])) for r in rows}
    for r in rows:
        h = loaded[(r["run"], r["estimator"])]
        assert h["t_s"][-1] == r["sim_duration_s"]  # the row's own flight
        n = len(h["t_s"])
        assert h["truth.pos_ned_m"].shape == (n, 3) and h["estimate.q_wxyz"].shape == (n, 4)
        assert h["setpoints.motor_cmd_rad_s"].shape == (n, 4) and "aid.gps_p.test_ratio" in h
    # Both filters of a run fly the same sensor streams with their own estimates; runs differ.
    assert not np.array_equal(loaded[(0, "srcdkf")]["estimate.pos_ned_m"], loaded[(0, "ekf")]["estimate.pos_ned_m"])
    assert not np.array_equal(loaded[(0, "srcdkf")]["truth.wind_ned_mps"], loaded[(1, "srcdkf")]["truth.wind_ned_mps"])
    # Everything is there now: a further resume flies nothing.
    assert histories.missing(tmp_path, rows) == set()
