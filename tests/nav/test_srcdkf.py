"""The SR-CDKF core: QR factor, weights, and the oracle against a Kalman filter."""

import numpy as np
import pytest

from vehicle_sim.nav.srcdkf import H_STEP, SrCdkf, cdkf_weights, nis, tria, update_factor


def test_tria_factor_reproduces_product_with_positive_diagonal():
    rng = np.random.default_rng(1)
    M = rng.normal(size=(7, 19))
    S = tria(M.copy())
    assert np.allclose(S @ S.T, M @ M.T, atol=1e-12)
    assert np.all(np.diag(S) > 0)
    assert np.allclose(np.triu(S, 1), 0.0)


def test_weights_sum_to_one_and_are_positive_for_covariance():
    for L in (6, 15, 21, 28):
        w0m, wim, c1, c2 = cdkf_weights(L, H_STEP)
        assert w0m + 2 * L * wim == pytest.approx(1.0)
        assert c1 == pytest.approx(1 / (2 * np.sqrt(3)))
        assert c2 == pytest.approx(np.sqrt(2) / 6)


def _random_factor(rng, n):
    A = rng.normal(size=(n, n))
    return np.linalg.cholesky(A @ A.T + n * np.eye(n))


def test_srcdkf_equals_kalman_filter_on_linear_model():
    rng = np.random.default_rng(7)
    n, nv, ny = 6, 3, 2
    F = np.eye(n) + 0.1 * rng.normal(size=(n, n))
    G = rng.normal(size=(n, nv))
    H = rng.normal(size=(ny, n))
    Sv = _random_factor(rng, nv) * 0.3
    Sq = np.diag(rng.uniform(0.01, 0.1, n))
    Sn = _random_factor(rng, ny) * 0.5
    x0 = rng.normal(size=n)
    S0 = _random_factor(rng, n)
    cdkf = SrCdkf(x0, S0)
    x, P = x0.copy(), S0 @ S0.T
    Q = G @ Sv @ Sv.T @ G.T + Sq @ Sq.T
    R = Sn @ Sn.T
    for _ in range(25):
        cdkf.predict(lambda xx, v: F @ xx + G @ v, Sv, Sq)
        x, P = F @ x, F @ P @ F.T + Q
        y = rng.normal(size=ny)
        nu, Sy = cdkf.update(lambda xx: H @ xx, y, Sn)
        Pyy = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(Pyy)
        nu_kf = y - H @ x
        x, P = x + K @ nu_kf, P - K @ Pyy @ K.T
        assert np.allclose(nu, nu_kf, atol=1e-9)
        assert np.allclose(Sy @ Sy.T, Pyy, atol=1e-9)
        assert nis(Sy, nu) == pytest.approx(nu_kf @ np.linalg.solve(Pyy, nu_kf), abs=1e-9)
        assert np.allclose(cdkf.x, x, atol=1e-9)
        assert np.allclose(cdkf.P, P, atol=1e-9)


def test_update_factor_stays_positive_definite_with_near_perfect_measurement():
    rng = np.random.default_rng(3)
    n = 5
    S = _random_factor(rng, n) * 100.0
    H = np.eye(n)
    Z = np.vstack([np.zeros(n), H_STEP * S.T, -H_STEP * S.T])
    Y = Z @ H.T
    dx, S_post, nu, Sy, K = update_factor(S, Y, np.ones(n), 1e-9 * np.eye(n), H_STEP)
    assert np.all(np.isfinite(S_post))
    assert np.all(np.diag(S_post) > 0)
    assert np.allclose(S_post @ S_post.T, 1e-18 * np.eye(n), atol=1e-15)


def test_cholesky_downdate_matches_dense_factorisation():
    from vehicle_sim.nav.srcdkf import cholupdate_down

    rng = np.random.default_rng(5)
    n = 6
    S = _random_factor(rng, n)
    U = 0.3 * rng.normal(size=(n, 2))
    L, ok = cholupdate_down(S, U)
    assert ok
    assert np.allclose(L, np.linalg.cholesky(S @ S.T - U @ U.T), atol=1e-12)


def test_downdate_reports_failure_instead_of_a_bad_factor():
    from vehicle_sim.nav.srcdkf import cholupdate_down

    _, ok = cholupdate_down(np.eye(3), np.array([[2.0], [0.0], [0.0]]))
    assert not ok


def test_downdate_and_joseph_qr_updates_agree():
    rng = np.random.default_rng(6)
    n, ny = 5, 2
    S = _random_factor(rng, n)
    H = rng.normal(size=(ny, n))
    Z = np.vstack([np.zeros(n), H_STEP * S.T, -H_STEP * S.T])
    Y = Z @ H.T
    Sn = 0.5 * np.eye(ny)
    a = update_factor(S, Y, np.ones(ny), Sn, H_STEP, False)
    b = update_factor(S, Y, np.ones(ny), Sn, H_STEP, True)
    assert np.allclose(a[0], b[0], atol=1e-12)
    assert np.allclose(a[1] @ a[1].T, b[1] @ b[1].T, atol=1e-10)


def test_masked_gain_update_factor_equals_dense_joseph_form():
    """A consider update (rows of K zeroed by a diagonal gain map) keeps an exact factor, also when a downdate was asked for."""
    rng = np.random.default_rng(7)
    n, ny = 6, 3
    S = _random_factor(rng, n)
    H = rng.normal(size=(ny, n))
    Y = np.vstack([np.zeros(n), H_STEP * S.T, -H_STEP * S.T]) @ H.T
    Sn = 0.4 * np.eye(ny)
    mask = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0])
    P = S @ S.T
    Pxy = P @ H.T
    Pyy = H @ P @ H.T + Sn @ Sn.T
    K = mask[:, None] * (Pxy @ np.linalg.inv(Pyy))
    P_joseph = P - K @ Pxy.T - Pxy @ K.T + K @ Pyy @ K.T
    for downdate in (False, True):
        dx, S_new, nu, _, _ = update_factor(S, Y, np.ones(ny), Sn, H_STEP, downdate, np.diag(mask))
        assert np.allclose(S_new @ S_new.T, P_joseph, atol=1e-12)
        assert np.all(dx[mask == 0.0] == 0.0)
        assert np.allclose(dx, K @ nu, atol=1e-12)
