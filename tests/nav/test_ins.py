"""The 16-state model: manifold hooks, process model, EKF Jacobians."""

import numpy as np
import pytest

from vehicle_sim.nav import state as st
from vehicle_sim.nav.ekf import InsEkf, measurement_jacobian, process_jacobian
from vehicle_sim.nav.ins import (
    SENSOR_DIM,
    InsSrcdkf,
    boxminus,
    boxplus,
    ins_step,
    observe,
    quat_to_euler,
)
from vehicle_sim.quat import quat_from_euler


def _state(rng):
    x = np.zeros(st.N_STATES)
    x[st.POS] = rng.normal(size=3)
    x[st.VEL] = rng.normal(size=3)
    x[st.QUAT] = quat_from_euler(*rng.uniform(-0.6, 0.6, 3))
    x[st.BA] = 0.05 * rng.normal(size=3)
    x[st.BG] = 0.01 * rng.normal(size=3)
    return x


@pytest.mark.parametrize("mode", [st.MODE_ERROR15, st.MODE_ADDITIVE16])
def test_boxminus_inverts_boxplus(mode):
    rng = np.random.default_rng(0)
    x = _state(rng)
    d = 0.1 * rng.normal(size=st.n_err(mode))
    y = np.empty(16)
    boxplus(x, d, mode, y)
    back = np.empty(st.n_err(mode))
    boxminus(y, x, mode, back)
    assert np.allclose(back, d, atol=1e-12)


def test_euler_round_trip():
    q = quat_from_euler(0.2, -0.3, 2.5)
    assert np.allclose(quat_to_euler(q), (0.2, -0.3, 2.5))


def test_level_vehicle_at_rest_stays_at_rest():
    x = np.zeros(16)
    x[st.QUAT] = quat_from_euler(0, 0, 1.0)
    out = np.empty(16)
    for _ in range(250):
        ins_step(x, np.zeros(6), np.zeros(3), np.array([0, 0, -9.80665]), 0.004, out)
        x = out.copy()
    assert np.allclose(x[st.VEL], 0, atol=1e-12)
    assert np.allclose(x[st.POS], 0, atol=1e-12)


def test_process_jacobian_matches_central_differences():
    rng = np.random.default_rng(1)
    x = _state(rng)
    gyro, accel, dt = np.array([0.3, -0.2, 0.5]), np.array([0.5, -0.3, -9.5]), 0.004
    F = process_jacobian(x, gyro, accel, dt)
    f0 = np.empty(16)
    ins_step(x, np.zeros(6), gyro, accel, dt, f0)
    J = np.zeros((15, 15))
    eps = 1e-6
    for j in range(15):
        cols = []
        for sgn in (1, -1):
            d = np.zeros(15)
            d[j] = sgn * eps
            xp, fp, e = np.empty(16), np.empty(16), np.empty(15)
            boxplus(x, d, st.MODE_ERROR15, xp)
            ins_step(xp, np.zeros(6), gyro, accel, dt, fp)
            boxminus(fp, f0, st.MODE_ERROR15, e)
            cols.append(e)
        J[:, j] = (cols[0] - cols[1]) / (2 * eps)
    assert np.allclose(F, J, atol=2e-5)


@pytest.mark.parametrize("sensor", sorted(SENSOR_DIM))
def test_measurement_jacobians_match_central_differences(sensor):
    rng = np.random.default_rng(2)
    x = _state(rng)
    par = np.array([0.33, -0.03, 0.37]) if sensor == 1 else np.array([4.0])
    ny = SENSOR_DIM[sensor]
    H = measurement_jacobian(sensor, x, par, ny)
    J = np.zeros((ny, 15))
    eps = 1e-6
    for j in range(15):
        ys = []
        for sgn in (1, -1):
            d = np.zeros(15)
            d[j] = sgn * eps
            xp, y = np.empty(16), np.empty(ny)
            boxplus(x, d, st.MODE_ERROR15, xp)
            observe(sensor, xp, par, y)
            ys.append(y)
        J[:, j] = (ys[0] - ys[1]) / (2 * eps)
    assert np.allclose(H, J, atol=1e-6)


def test_srcdkf_and_ekf_time_updates_agree_for_small_uncertainty():
    rng = np.random.default_rng(3)
    x = _state(rng)
    P = np.diag(np.r_[np.full(6, 0.1), np.full(3, 1e-3), np.full(6, 1e-3)] ** 2)
    sig = np.r_[np.full(3, 0.2), np.full(3, 0.005)]
    Sq = np.zeros((15, 6))
    Sq[9:, :] = 1e-4 * np.eye(6)
    a, b = InsSrcdkf(x, P, st.MODE_ERROR15), InsEkf(x, P, st.MODE_ERROR15)
    for _ in range(50):
        for f in (a, b):
            f.predict(np.array([0.2, 0.1, -0.3]), np.array([0.4, 0.2, -9.6]), 0.004, sig, Sq)
    assert np.allclose(a.x, b.x, atol=1e-5)
    assert np.allclose(a.covariance(), b.covariance(), rtol=1e-2, atol=1e-8)


def test_additive16_keeps_a_unit_quaternion_and_full_rank_factor():
    rng = np.random.default_rng(4)
    x = _state(rng)
    f = InsSrcdkf(x, np.eye(16) * 1e-2, st.MODE_ADDITIVE16)
    Sq = np.zeros((16, 4))
    Sq[6:10, :] = 1e-5 * np.eye(4)
    for _ in range(20):
        f.predict(np.array([0.5, 0, 0]), np.array([0, 0, -9.8]), 0.004, np.r_[np.full(3, 0.2), np.full(3, 0.01)], Sq)
    assert np.linalg.norm(f.x[st.QUAT]) == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diag(f.S) > 0)


def test_ekf_refuses_additive16():
    with pytest.raises(ValueError, match="error15"):
        InsEkf(np.zeros(16), np.eye(16), st.MODE_ADDITIVE16)


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_replay_run_of_time_updates_equals_one_update_per_window_bit_for_bit(kind):
    rng = np.random.default_rng(4)
    x = np.zeros(16)
    x[6:10] = quat_from_euler(0.1, -0.05, 1.0)
    P = np.diag(np.r_[np.full(3, 1.0), np.full(3, 0.1), np.full(3, 1e-3), np.full(3, 1e-4), np.full(3, 1e-6)])
    k = 7
    gyro, accel = rng.normal(0, 0.2, (k, 3)), np.array([0.0, 0.0, -9.8]) + rng.normal(0, 0.5, (k, 3))
    dt = np.full(k, 0.004)
    sigma = np.tile(np.r_[np.full(3, 0.05), np.full(3, 0.005)], (k, 1))
    Sq = np.tile(np.diag(np.full(15, 1e-4)), (k, 1, 1))
    one = InsSrcdkf(x, P, st.MODE_ERROR15) if kind == "srcdkf" else InsEkf(x, P, st.MODE_ERROR15)
    run = InsSrcdkf(x, P, st.MODE_ERROR15) if kind == "srcdkf" else InsEkf(x, P, st.MODE_ERROR15)
    steps = []
    for i in range(k):
        one.predict(gyro[i], accel[i], dt[i], sigma[i], Sq[i])
        steps.append(one.snapshot())
    snaps = run.predict_run(gyro, accel, dt, sigma, Sq)
    assert len(snaps) == k
    for (xa, Ca), (xb, Cb) in zip(steps, snaps):
        assert np.array_equal(xa, xb) and np.array_equal(Ca, Cb)
    assert np.array_equal(run.x, one.x) and np.array_equal(run.covariance(), one.covariance())


@pytest.mark.parametrize("filt_cls", [InsSrcdkf, InsEkf])
def test_gps_consider_update_leaves_attitude_and_matches_dense_joseph(filt_cls):
    """gps_updates_attitude=False: the GPS fix moves no attitude and P+ is the Joseph form of the masked K."""
    from vehicle_sim.nav.aiding.gps import attitude_consider_mask
    from vehicle_sim.nav.ins import SENSOR_GPS_PV

    rng = np.random.default_rng(11)
    x = np.zeros(st.N_STATES)
    x[st.QUAT] = quat_from_euler(0.1, -0.05, 1.0)
    A = rng.normal(size=(st.N_ERR15, st.N_ERR15))
    P = 0.01 * (A @ A.T) + 0.01 * np.eye(st.N_ERR15)  # correlated, so attitude would move
    f = filt_cls(x, P, st.MODE_ERROR15)
    y = np.array([1.0, -0.5, 0.2, 0.3, 0.1, -0.2])
    sigma = np.array([0.5, 0.5, 0.7, 0.3, 0.3, 0.3])
    mask = attitude_consider_mask(st.MODE_ERROR15)
    c = f.candidate(SENSOR_GPS_PV, y, sigma, np.zeros(1), mask)
    free = f.candidate(SENSOR_GPS_PV, y, sigma, np.zeros(1))
    assert np.array_equal(c.x[st.QUAT], x[st.QUAT])
    assert not np.allclose(free.x[st.QUAT], x[st.QUAT])
    H = np.zeros((6, st.N_ERR15))
    H[:, :6] = np.eye(6)
    Pxy = P @ H.T
    Pyy = H @ P @ H.T + np.diag(sigma**2)
    K = mask @ (Pxy @ np.linalg.inv(Pyy))
    P_joseph = P - K @ Pxy.T - Pxy @ K.T + K @ Pyy @ K.T
    P_new = c.cov @ c.cov.T if filt_cls is InsSrcdkf else c.cov
    assert np.allclose(P_new, P_joseph, atol=1e-12)


def test_merge_windows_groups_up_to_the_limit_and_keeps_single_windows_exact():
    from vehicle_sim.nav.ins import merge_windows

    rng = np.random.default_rng(3)
    gyro, accel = rng.standard_normal((7, 3)), rng.standard_normal((7, 3))
    dt = np.array([0.004, 0.004, 0.004, 0.004, 0.004, 0.004, 0.03])
    g, a, d, ends = merge_windows(gyro, accel, dt, 0.012, np.zeros(7, bool))
    assert ends.tolist() == [3, 6, 7]
    assert np.allclose(d, [0.012, 0.012, 0.03])
    assert np.allclose(g[0], gyro[:3].mean(axis=0)) and np.allclose(a[1], accel[3:6].mean(axis=0))
    assert np.array_equal(g[2], gyro[6]) and np.array_equal(a[2], accel[6])  # alone: exact
    g0, _, d0, ends0 = merge_windows(gyro, accel, dt, 0.0, np.zeros(7, bool))
    assert ends0.tolist() == list(range(1, 8)) and np.array_equal(g0, gyro) and np.array_equal(d0, dt)
    alone = np.zeros(7, bool)
    alone[1] = True  # an impact window is replayed on its own, with its own noise
    _, a1, _, ends1 = merge_windows(gyro, accel, dt, 0.012, alone)
    assert ends1.tolist() == [1, 2, 5, 6, 7] and np.array_equal(a1[1], accel[1])


@pytest.mark.parametrize("mode", [st.MODE_ERROR15, st.MODE_ADDITIVE16])
def test_sigma_columns_the_sensor_cannot_see_leave_its_observation_unchanged(mode):
    """The skip in ``srcdkf_measure``: columns after ``last_observed_row`` move no observed row."""
    from vehicle_sim.nav.ins import SENSOR_ACCEL, SENSOR_BARO, SENSOR_FLOW, SENSOR_GPS_PV, SENSOR_HEADING, SENSOR_MAG
    from vehicle_sim.nav.ins import boxplus, last_observed_row, observe

    rng = np.random.default_rng(5)
    x = np.zeros(st.N_STATES)
    x[st.QUAT] = quat_from_euler(0.1, -0.2, 0.7)
    x[st.VEL] = [1.0, -0.5, 0.2]
    x[st.I_POS + 2] = -5.0
    n = st.n_err(mode)
    par = {SENSOR_MAG: np.array([0.3, -0.05, 0.4]), SENSOR_BARO: np.array([12.0]), SENSOR_FLOW: np.array([5.0])}
    for sensor, ny in ((SENSOR_GPS_PV, 6), (SENSOR_BARO, 1), (SENSOR_HEADING, 1), (SENSOR_MAG, 3),
                       (SENSOR_FLOW, 2), (SENSOR_ACCEL, 3)):
        p = par.get(sensor, np.zeros(1))
        y0, y1 = np.empty(ny), np.empty(ny)
        observe(sensor, x, p, y0)
        last = last_observed_row(sensor, mode)
        d = np.zeros(n)
        d[last + 1 :] = rng.standard_normal(n - last - 1)
        xs = np.empty(st.N_STATES)
        boxplus(x, d, mode, xs)
        observe(sensor, xs, p, y1)
        assert np.array_equal(y0, y1), sensor
        d[last] = 0.1  # and the row itself is seen
        boxplus(x, d, mode, xs)
        observe(sensor, xs, p, y1)
        assert not np.array_equal(y0, y1), sensor


@pytest.mark.parametrize("filt_cls", [InsSrcdkf, InsEkf])
def test_yaw_only_heading_moves_neither_tilt_nor_accel_bias(filt_cls):
    """heading_yaw_only: a heading update with correlated P moves the yaw, not the tilt or b_a (issue #14 cause 1)."""
    from vehicle_sim.nav.aiding.mag import yaw_only_gain_map
    from vehicle_sim.nav.ins import SENSOR_HEADING

    rng = np.random.default_rng(5)
    x = np.zeros(st.N_STATES)
    x[st.QUAT] = quat_from_euler(0.3, -0.2, 1.0)  # tilted 0.36 rad: body z is not down
    A = rng.normal(size=(st.N_ERR15, st.N_ERR15))
    P = 0.01 * (A @ A.T) + 0.01 * np.eye(st.N_ERR15)
    f = filt_cls(x, P, st.MODE_ERROR15)
    y, sigma = np.array([1.2]), np.array([0.05])
    G = yaw_only_gain_map(x[st.QUAT], st.MODE_ERROR15)
    c = f.candidate(SENSOR_HEADING, y, sigma, np.zeros(1), G)
    free = f.candidate(SENSOR_HEADING, y, sigma, np.zeros(1))
    r0, p0, y0 = quat_to_euler(x[st.QUAT])
    r1, p1, y1 = quat_to_euler(c.x[st.QUAT])
    rf, pf, _ = quat_to_euler(free.x[st.QUAT])
    down = lambda q: np.array([2 * (q[1] * q[3] - q[0] * q[2]), 2 * (q[2] * q[3] + q[0] * q[1]),  # noqa: E731
                               q[0] ** 2 - q[1] ** 2 - q[2] ** 2 + q[3] ** 2])
    assert np.allclose(down(c.x[st.QUAT]), down(x[st.QUAT]), atol=1e-9)  # gravity in the body frame unchanged
    assert not np.allclose(down(free.x[st.QUAT]), down(x[st.QUAT]), atol=1e-4)
    assert abs(y1 - y0) > 0.01
    assert np.array_equal(c.x[st.BA], x[st.BA]) and not np.allclose(free.x[st.BA], x[st.BA])
    P_new = c.cov @ c.cov.T if filt_cls is InsSrcdkf else c.cov
    assert np.allclose(np.diag(P_new)[st.E_BA], np.diag(P)[st.E_BA], rtol=0, atol=1e-12)  # b_a keeps its variance
    assert np.all(np.linalg.eigvalsh(0.5 * (P_new + P_new.T)) > 0)
