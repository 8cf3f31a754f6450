import numpy as np
import pytest

from vehicle_sim.evaluation import monte_carlo, report
from vehicle_sim.evaluation.monte_carlo import NeesSeries

from tests.evaluation import crafted

OFFSET = np.array([2.0, -1.0, 0.5])


def _series(t, full, position=None, velocity=None, attitude=None):
    n = len(t)
    blocks = {"position": position, "velocity": velocity, "attitude": attitude}
    return NeesSeries(np.asarray(t, float), np.asarray(full, float),
                      {k: np.full(n, 3.0) if v is None else np.asarray(v, float) for k, v in blocks.items()})


def _report(seed, estimation=None, mission=None, hover_true=None):
    return {"estimator": "srcdkf", "attitude_mode": "error15", "seed": seed, "estimation": estimation or {},
            "mission": mission, "hover_true": hover_true}


def test_mc_band_is_the_estimator_notes_band_and_narrows_with_more_runs():
    # docs/estimator.md 4.2: M = 20 gives [12.7, 17.5] for 15 states and [2.02, 4.16] for a 3-state block.
    assert monte_carlo.mc_band(20, 15) == pytest.approx((12.7, 17.5), abs=0.05)
    assert monte_carlo.mc_band(20, 3) == pytest.approx((2.02, 4.16), abs=0.005)
    # One run: the single-run band the per-seed report counts against.
    assert monte_carlo.mc_band(1, 15) == pytest.approx(report.NEES15_BAND, abs=1e-3)
    lo5, hi5 = monte_carlo.mc_band(5, 15)
    lo20, hi20 = monte_carlo.mc_band(20, 15)
    assert lo5 < lo20 < 15 < hi20 < hi5
    with pytest.raises(ValueError, match="runs >= 1"):
        monte_carlo.mc_band(0, 15)


def test_nees_series_scores_each_block_against_its_own_covariance():
    t = np.arange(0.0, 2.0, 0.04)
    k = len(t)
    true_world = np.column_stack([np.sin(t), np.cos(t), -5.0 + 0 * t])
    err = np.array([0.3, -0.4, 0.0])
    yaw = np.radians(2.0)
    q_est = np.tile([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], (k, 1))
    P_diag = np.r_[np.full(3, 0.25), np.full(3, 1.0), np.full(3, 1e-4), np.full(6, 1.0)]
    rec = crafted.recording(t, true_world - OFFSET + err, true_world, OFFSET, P_diag, q_est=q_est)
    s = monte_carlo.nees_series(rec)
    assert s.t_s == pytest.approx(t)
    assert s.blocks["position"] == pytest.approx(np.full(k, 0.25 / 0.25))
    assert s.blocks["velocity"] == pytest.approx(np.zeros(k))
    assert s.blocks["attitude"] == pytest.approx(np.full(k, yaw**2 / 1e-4))
    assert s.full == pytest.approx(s.blocks["position"] + s.blocks["attitude"])  # P is block diagonal


def test_average_aligns_epochs_by_index_over_the_shortest_run():
    a = _series([1.00, 1.04, 1.08, 1.12, 1.16], [10.0] * 5, position=[1.0] * 5)
    b = _series([1.04, 1.08, 1.12], [20.0] * 3, position=[5.0] * 3)
    avg = monte_carlo.average([a, b])
    assert avg.t_s == pytest.approx([1.02, 1.06, 1.10])
    assert avg.full == pytest.approx([15.0] * 3)
    assert avg.blocks["position"] == pytest.approx([3.0] * 3)
    assert monte_carlo.epoch_time_spread_s([a, b]) == pytest.approx(0.04)
    with pytest.raises(ValueError, match="at least one run"):
        monte_carlo.average([])


def test_summary_counts_the_averaged_epochs_inside_the_m_run_band():
    t = [0.0, 0.04, 0.08, 0.12]
    # Averages per epoch: 15 and 16 inside the M = 2 band, 100 above it, 1 below it.
    a = _series(t, [14.0, 16.0, 100.0, 1.0], velocity=[3.0, 3.0, 3.0, 40.0])
    b = _series(t, [16.0, 16.0, 100.0, 1.0], velocity=[3.0, 3.0, 3.0, 40.0])
    s = monte_carlo.summarise([a, b], [_report(4), _report(9)])
    lo, hi = monte_carlo.mc_band(2, 15)
    assert s["nees_mc_band"] == pytest.approx([lo, hi]) and lo < 15.0 and 16.0 < hi < 100.0
    assert s["nees_mc_band_fraction"] == 0.5
    assert s["nees_mc_mean"] == pytest.approx((15.0 + 16.0 + 100.0 + 1.0) / 4)
    assert s["nees_mc_block_band"] == pytest.approx(list(monte_carlo.mc_band(2, 3)))
    assert s["nees_mc_block_band_fraction"] == {"position": 1.0, "velocity": 0.75, "attitude": 1.0}
    assert s["nees_mc_block_mean"]["velocity"] == pytest.approx((3 * 3.0 + 40.0) / 4)
    assert s["runs"] == 2 and s["seeds"] == [4, 9] and s["epochs"] == 4
    with pytest.raises(ValueError, match="one NEES series per report"):
        monte_carlo.summarise([a], [_report(4), _report(9)])


def test_a_run_that_never_aligned_leaves_the_nees_figures_null():
    s = monte_carlo.summarise([_series([0.0], [15.0]), _series([], [])], [_report(0), _report(1)])
    assert s["epochs"] == 0 and s["nees_mc_mean"] is None and s["nees_mc_band_fraction"] is None
    assert s["nees_mc_block_band_fraction"] == {"position": None, "velocity": None, "attitude": None}


def test_across_seeds_summarises_only_the_figures_the_scenario_has():
    reports = [
        _report(0, {"horizontal_rmse_m": 1.0, "velocity_rmse_mps": [0.1, 0.2, 0.3]},
                mission={"mean_track_deviation_m": 0.5, "waypoints_reached": 5.0, "landed": True}),
        _report(1, {"horizontal_rmse_m": 3.0, "velocity_rmse_mps": [0.3, 0.2, 0.1]},
                mission={"mean_track_deviation_m": None, "waypoints_reached": 4.0, "landed": False}),
        # A run that never aligned has no estimation figures: it is not counted in them.
        _report(2, {"horizontal_rmse_m": None, "velocity_rmse_mps": [None, None, None]},
                mission={"mean_track_deviation_m": None, "waypoints_reached": 0.0, "landed": False}),
    ]
    a = monte_carlo.across_seeds(reports)
    assert set(a) == {"horizontal_rmse_m", "velocity_rmse_mps", "mean_track_deviation_m", "waypoints_reached", "landed"}
    assert a["horizontal_rmse_m"] == {"mean": 2.0, "min": 1.0, "max": 3.0, "runs": 2}
    assert a["velocity_rmse_mps"]["mean"] == pytest.approx([0.2, 0.2, 0.2]) and a["velocity_rmse_mps"]["runs"] == 2
    assert a["velocity_rmse_mps"]["max"] == pytest.approx([0.3, 0.2, 0.3])
    assert a["mean_track_deviation_m"] == {"mean": 0.5, "min": 0.5, "max": 0.5, "runs": 1}
    assert a["landed"]["mean"] == pytest.approx(1 / 3) and a["waypoints_reached"]["min"] == 0.0


def test_seeds_are_written_with_consecutive_runs_as_ranges():
    assert monte_carlo.seeds_text((0, 1, 2, 5, 7, 8)) == "0-2,5,7-8"
    assert monte_carlo.seeds_text((3,)) == "3"
