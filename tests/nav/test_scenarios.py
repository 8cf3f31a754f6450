"""Accuracy, consistency and fault handling on synthetic flights (truth known, never read by the filter)."""

import numpy as np
import pytest

from tests.nav.metrics import errors, rms
from tests.nav.synth import HOME, SynthOptions, make_flight
from vehicle_sim import geodesy
from vehicle_sim.nav import health
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.runner import run

GYRO_BIAS = np.array(SynthOptions().gyro_bias)
ACCEL_BIAS = np.array(SynthOptions().accel_bias)


def _err(h, fl):
    return errors(h, fl.t_s, fl.pos_ned_m, fl.vel_ned_mps, fl.q_wxyz, HOME)


@pytest.fixture(scope="module")
def nominal_runs(nominal_flight):
    return {
        (k, a, n): run(nominal_flight.samples, k, a, naive_gps=n, every_n_imu=5)
        for k, a, n in [("srcdkf", "error15", False), ("srcdkf", "additive16", False), ("ekf", "error15", False),
                        ("srcdkf", "error15", True)]
    }


@pytest.mark.parametrize("key", [("srcdkf", "error15", False), ("srcdkf", "additive16", False),
                                 ("ekf", "error15", False)])
def test_accuracy_on_circling_flight_meets_targets(nominal_flight, nominal_runs, key):
    h = nominal_runs[key]
    e = _err(h, nominal_flight)
    m = h.t_s > 8.0
    assert np.degrees(rms(e["tilt"], m)).max() < 1.0
    assert np.degrees(rms(e["yaw"], m)) < 3.0
    horiz = rms(np.linalg.norm(e["pos"][:, :2], axis=1), m)
    assert horiz < 2.0
    gps_err = nominal_flight.gps_pos_ned_m - nominal_flight.pos_ned_m[np.round(nominal_flight.gps_t_s / 0.004).astype(int)]
    assert horiz <= rms(np.linalg.norm(gps_err[:, :2], axis=1))
    assert rms(np.linalg.norm(e["vel"], axis=1), m) < 0.3
    assert h.resets == 0


def test_nees_inside_single_run_band_at_most_epochs(nominal_flight, nominal_runs):
    h = nominal_runs[("srcdkf", "error15", False)]
    e = _err(h, nominal_flight)
    # truth-minus-estimate for every block (the attitude error is already true w.r.t. estimate)
    x = np.hstack([-e["pos"], -e["vel"], e["att"], -(h.accel_bias_mps2 - ACCEL_BIAS), -(h.gyro_bias_rad_s - GYRO_BIAS)])
    nees = np.einsum("ni,ni->n", x, np.linalg.solve(h.cov, x[..., None])[..., 0])
    m = h.t_s > 8.0
    inside = (nees[m] > 6.262) & (nees[m] < 27.488)  # chi2(15) 2.5 % / 97.5 %
    assert inside.mean() >= 0.9


def test_delayed_gps_fusion_beats_naive_fusion_in_manoeuvres(nominal_flight, nominal_runs):
    m = nominal_runs[("srcdkf", "error15", False)].t_s > 10.0
    delayed = rms(np.linalg.norm(_err(nominal_runs[("srcdkf", "error15", False)], nominal_flight)["pos"][:, :2], axis=1), m)
    naive = rms(np.linalg.norm(_err(nominal_runs[("srcdkf", "error15", True)], nominal_flight)["pos"][:, :2], axis=1), m)
    assert delayed < 0.8 * naive


def test_gps_outage_with_flow_and_baro_drifts_little():
    fl = make_flight(SynthOptions(duration_s=85.0, radius_m=6.0, speed_mps=1.0, height_m=4.0,
                                  gps_outage=(20.0, 80.0), seed=3))
    h = run(fl.samples, every_n_imu=5)
    e = _err(h, fl)
    out = (h.t_s >= 20.12) & (h.t_s < 80.0)
    k0 = np.argmax(out)
    horiz = np.linalg.norm(e["pos"][:, :2], axis=1)
    assert horiz[out].max() - horiz[k0] < 3.0
    assert np.abs(e["pos"][out, 2] - e["pos"][k0, 2]).max() < 0.5
    assert np.all(h.flags[out] & health.FLAG_POS_HORIZ_REL)
    assert not np.any(h.flags[out & (h.t_s > 26.0)] & health.FLAG_POS_HORIZ_ABS)


@pytest.fixture(scope="module")
def fault_run():
    fl = make_flight(SynthOptions(duration_s=50.0, gps_jump=(20.0, 25.0, 50.0), baro_spike=(30.0, 15.0),
                                  mag_disturb=(35.0, 45.0, 0.15), seed=4))
    est = Estimator()
    return fl, run(fl.samples, every_n_imu=5, estimator=est), est


def test_fifty_metre_gps_jump_is_rejected_and_flagged(fault_run):
    fl, h, _ = fault_run
    during = (h.t_s > 20.5) & (h.t_s < 25.0)
    assert np.all(h.flags[during] & health.FLAG_GPS_GLITCH)
    assert np.all(h.ratios[during, 1] > 1.0)
    e = _err(h, fl)
    assert np.linalg.norm(e["pos"][during, :2], axis=1).max() < 1.0


def test_baro_spike_is_rejected(fault_run):
    fl, h, _ = fault_run
    e = _err(h, fl)
    near = (h.t_s > 29.0) & (h.t_s < 31.0)
    before = np.abs(e["pos"][(h.t_s > 27.0) & (h.t_s < 29.0), 2]).max()
    assert np.abs(e["pos"][near, 2]).max() < before + 0.1


def test_magnetic_disturbance_does_not_tilt_the_attitude(fault_run):
    fl, h, _ = fault_run
    e = _err(h, fl)
    during = (h.t_s > 35.0) & (h.t_s < 47.0)
    assert np.degrees(np.abs(e["tilt"][during])).max() < 1.0


def test_no_nan_anywhere_under_faults(fault_run):
    _, h, est = fault_run
    for a in (h.pos_ned_m, h.vel_ned_mps, h.q_wxyz, h.cov, h.ratios):
        assert np.all(np.isfinite(a))
    assert all(np.isfinite(v) for v in est.status().named_values().values())


def _yaw_recovery(kind, seed):
    fl = make_flight(SynthOptions(duration_s=45.0, seed=10 + seed))
    est = Estimator(kind=kind)
    t_err = None
    for s in fl.samples:
        est.handle(s)
        if est.aligned and t_err is None and s.t_s > 7.0:
            from vehicle_sim.nav.ins import quat_to_euler

            est.reset_yaw(quat_to_euler(est.solution().q_wxyz)[2] + np.pi / 2, np.pi / 2)
            t_err = s.t_s
    return fl, est, t_err


def _yaw_error_after(kind, seed):
    fl = make_flight(SynthOptions(duration_s=45.0, seed=10 + seed))
    est = Estimator(kind=kind)
    hist_t, hist_y = [], []
    from vehicle_sim.nav.ins import quat_to_euler, wrap_pi

    done = False
    for s in fl.samples:
        est.handle(s)
        if not est.aligned or s.t_s < 7.0 or type(s).__name__ != "ImuSample":
            continue
        if not done:
            est.reset_yaw(quat_to_euler(est.solution().q_wxyz)[2] + np.pi / 2, np.pi / 2)
            done = True
        k = int(round(s.t_s / 0.004))
        hist_t.append(s.t_s)
        hist_y.append(wrap_pi(quat_to_euler(est.solution().q_wxyz)[2] - quat_to_euler(fl.q_wxyz[k])[2]))
    return np.array(hist_t), np.abs(np.degrees(hist_y))


def test_ninety_degree_yaw_error_recovers_and_srcdkf_is_no_worse_than_ekf():
    after_cdkf, after_ekf = [], []
    for seed in range(5):
        t, y = _yaw_error_after("srcdkf", seed)
        assert y[(t > 7.0 + 30.0)].max() < 5.0
        after_cdkf.append(np.sqrt(np.mean(y[t > 17.0] ** 2)))
        t, y = _yaw_error_after("ekf", seed)
        after_ekf.append(np.sqrt(np.mean(y[t > 17.0] ** 2)))
    assert np.mean(after_cdkf) <= 1.1 * np.mean(after_ekf)
