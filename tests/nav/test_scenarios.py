"""Accuracy, NEES consistency, delay benefit and yaw recovery on synthetic flights.

The synthetic sensors match the filter's noise model, so NEES here checks the filter
machinery itself; the world tests (test_world.py) check the same targets on the real
sensor models.
"""

import numpy as np
import pytest

from tests.nav.metrics import errors, rms
from tests.nav.synth import HOME, SynthOptions, make_flight
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.ins import quat_to_euler
from vehicle_sim.nav.runner import run

GYRO_BIAS = np.array(SynthOptions().gyro_bias)
ACCEL_BIAS = np.array(SynthOptions().accel_bias)


def _err(h, fl):
    return errors(h, fl.t_s, fl.pos_ned_m, fl.vel_ned_mps, fl.q_wxyz, HOME)


@pytest.fixture(scope="module")
def nominal_runs(nominal_flight):
    return {
        (k, a, n): run(nominal_flight.samples, k, a, naive_gps=n, every_n_imu=5)
        for k, a, n in [("srcdkf", "error15", False), ("srcdkf", "additive16", False), ("srcdkf", "error15", True)]
    }


@pytest.mark.parametrize("key", [("srcdkf", "error15", False), ("srcdkf", "additive16", False)])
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
    """NEES over all states but absolute height, in the single-run chi2(14) 95 % band.

    Absolute height is left out: the baro is relative, its offset is referenced to
    the origin fix's GPS height, and that datum error is not a state (no baro-bias
    state in the paper's 16), so P_DD is too small by construction (README).
    """
    h = nominal_runs[("srcdkf", "error15", False)]
    e = _err(h, nominal_flight)
    # truth-minus-estimate for every block (the attitude error is already true w.r.t. estimate)
    x = np.hstack([-e["pos"], -e["vel"], e["att"], -(h.accel_bias_mps2 - ACCEL_BIAS), -(h.gyro_bias_rad_s - GYRO_BIAS)])
    keep = [0, 1] + list(range(3, 15))
    P = h.cov[:, keep][:, :, keep]
    x = x[:, keep]
    nees = np.einsum("ni,ni->n", x, np.linalg.solve(P, x[..., None])[..., 0])
    m = h.t_s > 8.0
    inside = (nees[m] > 5.629) & (nees[m] < 26.119)  # chi2(14) 2.5 % / 97.5 %
    assert inside.mean() >= 0.9


def test_delayed_gps_fusion_beats_naive_fusion_in_manoeuvres(nominal_flight, nominal_runs):
    m = nominal_runs[("srcdkf", "error15", False)].t_s > 10.0
    delayed = rms(np.linalg.norm(_err(nominal_runs[("srcdkf", "error15", False)], nominal_flight)["pos"][:, :2], axis=1), m)
    naive = rms(np.linalg.norm(_err(nominal_runs[("srcdkf", "error15", True)], nominal_flight)["pos"][:, :2], axis=1), m)
    assert delayed < 0.8 * naive


def _yaw_error_after(kind, fl):
    """Yaw error history after a 90 deg yaw error (sigma 90 deg) is put in at 3 s."""
    est = Estimator(kind=kind)
    n = 0
    for s in fl.samples:
        est.handle(s)
        n += 1
        if est.aligned and s.t_s >= 3.0:
            break
    est.reset_yaw(quat_to_euler(est.solution().q_wxyz)[2] + np.pi / 2, np.pi / 2)
    h = run(fl.samples[n:], every_n_imu=25, estimator=est)
    return h.t_s, np.degrees(np.abs(_err(h, fl)["yaw"]))


def test_ninety_degree_yaw_error_recovers_and_srcdkf_is_no_worse_than_ekf():
    after_cdkf, after_ekf = [], []
    for seed in range(5):
        fl = make_flight(SynthOptions(duration_s=34.0, still_s=3.0, seed=10 + seed))
        t, y = _yaw_error_after("srcdkf", fl)
        assert y[t > 3.0 + 30.0].size and y[t > 3.0 + 30.0].max() < 5.0
        after_cdkf.append(rms(y, t > 13.0))
        t, y = _yaw_error_after("ekf", fl)
        after_ekf.append(rms(y, t > 13.0))
    assert np.mean(after_cdkf) <= 1.1 * np.mean(after_ekf)
