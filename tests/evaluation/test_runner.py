"""Short versions of every built-in scenario: the report has every documented key, finite or null."""

import dataclasses
import math

import pytest

from vehicle_sim.evaluation import runner
from vehicle_sim.evaluation.scenarios import resolve
from vehicle_sim.scenario import BaroSpike, Faults, FlowDropout, GpsJump, GpsLoss, MagDisturbance

HOVER_KEYS = {"north_1sigma_m", "east_1sigma_m", "down_1sigma_m", "max_horizontal_m", "max_speed_mps"}
ESTIMATION_KEYS = {"position_rmse_m", "velocity_rmse_mps", "attitude_rmse_deg", "max_attitude_error_deg",
                   "nees_mean", "nees_band_fraction", "gps_raw_position_rmse_m"}
MISSION_KEYS = {"waypoints_total", "waypoints_reached", "mean_track_deviation_m", "max_track_deviation_m",
                "mean_track_deviation_true_m", "max_track_deviation_true_m", "lap_time_s", "landed"}
TOP_KEYS = {"scenario", "world_profile", "estimator", "attitude_mode", "seed", "sim_duration_s", "wall_s", "realtime_factor",
            "hover", "hover_true", "estimation", "mission", "faults", "estimator_cost_us"}


def _finite(v):
    return isinstance(v, float) and math.isfinite(v)


def check_report(rep, hover, mission, faults, nullable=()):
    """Every documented key present; numbers finite floats (ints for counts), None only where allowed."""
    assert TOP_KEYS <= rep.keys()
    assert isinstance(rep["scenario"], str) and rep["estimator"] in ("srcdkf", "ekf")
    assert isinstance(rep["seed"], int)
    for k in ("sim_duration_s", "wall_s", "realtime_factor"):
        assert _finite(rep[k]) and rep[k] > 0, k
    for key, present in (("hover", hover), ("hover_true", hover)):
        if present:
            assert set(rep[key]) == HOVER_KEYS and all(_finite(v) for v in rep[key].values()), rep[key]
        else:
            assert rep[key] is None
    est = rep["estimation"]
    assert ESTIMATION_KEYS <= est.keys()
    for k in ("position_rmse_m", "velocity_rmse_mps", "attitude_rmse_deg", "gps_raw_position_rmse_m"):
        assert len(est[k]) == 3 and all(_finite(v) for v in est[k]), (k, est[k])
    assert _finite(est["max_attitude_error_deg"]) and _finite(est["nees_mean"])
    if mission:
        m = rep["mission"]
        assert set(m) == MISSION_KEYS
        assert isinstance(m["waypoints_total"], float) and isinstance(m["waypoints_reached"], float)
        assert 0 <= m["waypoints_reached"] <= m["waypoints_total"]
        assert isinstance(m["landed"], bool)
        for k in MISSION_KEYS - {"waypoints_total", "waypoints_reached", "landed"}:
            assert _finite(m[k]) or (m[k] is None and k in nullable), (k, m[k])
    else:
        assert rep["mission"] is None
    if faults:
        f = rep["faults"]
        assert set(f) == {"gps_outage_drift_m", "rejected"}
        assert _finite(f["gps_outage_drift_m"]) or (f["gps_outage_drift_m"] is None and "gps_outage_drift_m" in nullable)
        assert set(f["rejected"]) == {"gps", "mag", "baro", "flow"}
        assert all(isinstance(v, int) and v >= 0 for v in f["rejected"].values())
    else:
        assert rep["faults"] is None
    cost = rep["estimator_cost_us"]
    assert _finite(cost["time_update_median"]) and _finite(cost["measurement_update_median"])


def test_short_hover_scores_the_hold_and_flies_the_mission_file():
    sc = resolve("hover").shortened(16.0)
    run = runner.run(sc, "srcdkf", seed=1)
    check_report(run.report, hover=True, mission=True, faults=False,
                 nullable={"mean_track_deviation_m", "max_track_deviation_m", "mean_track_deviation_true_m",
                           "max_track_deviation_true_m", "lap_time_s"})
    rep = run.report
    assert rep["scenario"] == "hover" and rep["sim_duration_s"] == pytest.approx(16.0, abs=0.05)
    # The controller flies its own estimate: the solution stays near the setpoint.
    assert rep["hover"]["max_horizontal_m"] < 1.0
    assert rep["mission"]["waypoints_reached"] >= 2  # takeoff and the loiter point


def test_short_loop_measures_track_deviation():
    run = runner.run(resolve("loop").shortened(22.0), "ekf", seed=2)
    check_report(run.report, hover=False, mission=True, faults=False, nullable={"lap_time_s"})
    m = run.report["mission"]
    assert m["waypoints_reached"] >= 2 and m["max_track_deviation_true_m"] < 5.0


def test_short_gps_outage_reports_the_drift():
    sc = resolve("gps-outage")
    sc = dataclasses.replace(sc, duration_s=18.0, world=dataclasses.replace(
        sc.world, faults=Faults(gps_loss=(GpsLoss(10.0, 16.0),))))
    run = runner.run(sc, "srcdkf", seed=3)
    check_report(run.report, hover=True, mission=False, faults=True)
    assert 0.0 <= run.report["faults"]["gps_outage_drift_m"] < 5.0


def test_short_faults_counts_the_gps_jump_rejections():
    sc = resolve("faults")
    faults = Faults(gps_jump=(GpsJump(9.0, 3.0, 50.0, 90.0),), mag_disturbance=(MagDisturbance(12.0, 14.0),),
                    baro_spike=(BaroSpike(14.5, 1.0, 5.0),), flow_dropout=(FlowDropout(15.0, 16.0),))
    sc = dataclasses.replace(sc, duration_s=17.0, world=dataclasses.replace(sc.world, faults=faults))
    run = runner.run(sc, "srcdkf", seed=4)
    check_report(run.report, hover=True, mission=False, faults=True, nullable={"gps_outage_drift_m"})
    assert run.report["faults"]["gps_outage_drift_m"] is None
    assert run.report["faults"]["rejected"]["gps"] >= 5  # 3 s of 50 m jump at 5 Hz


def test_short_agile_starts_with_the_heading_error():
    run = runner.run(resolve("agile").shortened(14.0), "srcdkf", seed=5)
    check_report(run.report, hover=False, mission=True, faults=False, nullable={"lap_time_s"})
    assert run.report["estimation"]["max_attitude_error_deg"] > 30.0


def test_ekf_with_additive16_is_refused():
    with pytest.raises(ValueError, match="error15 only"):
        runner.run(resolve("loop").shortened(1.0), "ekf", "additive16")
