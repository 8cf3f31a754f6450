"""Square-root central-difference Kalman filter core (van der Merwe 2004, ch. 3).

Symbols (docs/estimator.md section 1), n error-state rows, L augmented dimension:

- ``S``  (n, n) lower-triangular factor of the state covariance, P = S S^T;
- ``D``  (2L+1, n) propagated sigma points as deltas from the central point,
  D_i = f(X_i) boxminus f(X_0) (plain differences for vector states);
- ``Y``  (2n+1, ny) predicted observations of the redrawn sigma points;
- ``Sq`` (n, nq) factor of *additive* process noise, ``Sn`` (ny, ny) of the
  measurement noise (both enter the QR as extra columns, which is exact, 1.5);
- ``K``  (n, ny) gain, ``Sy`` (ny, ny) innovation factor, ``nu`` innovation.

The step is h = sqrt(3) (Gaussian kurtosis). Covariance weights are both
positive, so every square-root update is a pure QR (``tria``); the measurement
update uses the Joseph-like compound factor qr[S - K C, K Sn, K D], which is a
sum of squares and cannot lose positive-definiteness (1.6).

The kernels here are the single implementation of the equations: the compiled
INS filter (``ins.py``) calls them, and the generic ``SrCdkf`` class below wraps
them with Python callables for the oracle test against a Kalman filter.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit, uint64

H_STEP = math.sqrt(3.0)


@njit(cache=True, error_model="numpy")
def cdkf_weights(L: int, h: float) -> tuple[float, float, float, float]:
    """Return (w0m, wim, sqrt(wc1), sqrt(wc2)) for augmented dimension L (1.1)."""
    h2 = h * h
    w0m = (h2 - L) / h2
    wim = 1.0 / (2.0 * h2)
    return w0m, wim, 1.0 / (2.0 * h), math.sqrt(h2 - 1.0) / (2.0 * h2)


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract", "nsz", "arcp"})
def tria(M: np.ndarray) -> np.ndarray:
    """Lower-triangular S with S S^T = M M^T, positive diagonal (``qr{M}`` of 1.2).

    Householder reflections applied from the right, row by row, so every inner
    loop runs along a contiguous row. ``M`` (n, m), m >= n, is overwritten.
    The inner loops index with unsigned integers: numba then skips its
    negative-index wraparound, and LLVM vectorises the rows with plain loads
    instead of gathers (2.3x faster, same result).
    """
    n, m = M.shape
    um = uint64(m)
    for j in range(n):
        uj = uint64(j)
        s = 0.0
        for k in range(uj, um):
            s += M[j, k] * M[j, k]
        nrm = math.sqrt(s)
        x0 = M[j, j]
        alpha = -nrm if x0 >= 0.0 else nrm
        v0 = x0 - alpha
        vv = s - x0 * x0 + v0 * v0
        if vv > 0.0:
            beta = 2.0 / vv
            for i in range(j + 1, n):
                w = M[i, j] * v0
                for k in range(uj + uint64(1), um):
                    w += M[i, k] * M[j, k]
                w *= beta
                M[i, j] -= w * v0
                for k in range(uj + uint64(1), um):
                    M[i, k] -= w * M[j, k]
        M[j, j] = alpha
    S = np.zeros((n, n))
    for j in range(n):
        sign = -1.0 if M[j, j] < 0.0 else 1.0
        for i in range(j, n):
            S[i, j] = sign * M[i, j]
    return S


@njit(cache=True, error_model="numpy")
def cholupdate_down(S: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, bool]:
    """Factor of S S^T - U U^T by hyperbolic rotations, one column of U at a time (1.6).

    Returns:
        (new factor, ok); ok is False when a pivot would turn non-positive, and
        then the factor is meaningless and the caller must fall back.
    """
    n = S.shape[0]
    L = S.copy()
    for c in range(U.shape[1]):
        u = U[:, c].copy()
        for j in range(n):
            d = L[j, j]
            r2 = d * d - u[j] * u[j]
            if not (r2 > 1e-14 * d * d) or not math.isfinite(r2):
                return L, False
            r = math.sqrt(r2)
            cc = r / d
            ss = u[j] / d
            L[j, j] = r
            for i in range(j + 1, n):
                L[i, j] = (L[i, j] - ss * u[i]) / cc
                u[i] = cc * u[i] - ss * L[i, j]
    return L, True


@njit(cache=True, error_model="numpy")
def forward_solve(Lo: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve Lo X = B for lower-triangular Lo (n, n), B (n, k)."""
    n, k = B.shape
    X = np.empty((n, k))
    for c in range(k):
        for i in range(n):
            acc = B[i, c]
            for j in range(i):
                acc -= Lo[i, j] * X[j, c]
            X[i, c] = acc / Lo[i, i]
    return X


@njit(cache=True, error_model="numpy")
def backward_solve_t(Lo: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve Lo^T X = B for lower-triangular Lo (n, n), B (n, k)."""
    n, k = B.shape
    X = np.empty((n, k))
    for c in range(k):
        for i in range(n - 1, -1, -1):
            acc = B[i, c]
            for j in range(i + 1, n):
                acc -= Lo[j, i] * X[j, c]
            X[i, c] = acc / Lo[i, i]
    return X


@njit(cache=True, error_model="numpy")
def sigma_deltas(Sa: np.ndarray, h: float) -> np.ndarray:
    """Sigma-point perturbations [0, +h Sa, -h Sa] as rows, shape (2L+1, L) (1.3-2)."""
    L = Sa.shape[0]
    Z = np.zeros((2 * L + 1, L))
    for i in range(L):
        for r in range(L):
            Z[1 + i, r] = h * Sa[r, i]
            Z[1 + L + i, r] = -h * Sa[r, i]
    return Z


@njit(cache=True, error_model="numpy")
def predict_factor(D: np.ndarray, Sq: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Time-update mean and factor from propagated deltas (1.3-4..6).

    Args:
        D: (2L+1, n) propagated points minus (boxminus) the propagated central point.
        Sq: (n, nq) factor of additive process noise (nq may be 0).
        h: CDKF step.

    Returns:
        (mean delta (n,) to boxplus onto the central point, S^- (n, n)).
    """
    npts, n = D.shape
    L = (npts - 1) // 2
    w0m, wim, c1, c2 = cdkf_weights(L, h)
    mean = np.empty(n)
    for r in range(n):
        acc = 0.0
        for i in range(1, npts):
            acc += D[i, r]
        mean[r] = w0m * D[0, r] + wim * acc
    nq = Sq.shape[1]
    M = np.empty((n, 2 * L + nq))
    for r in range(n):
        d0 = 2.0 * D[0, r]
        for i in range(L):
            a = D[1 + i, r]
            b = D[1 + L + i, r]
            M[r, i] = c1 * (a - b)
            M[r, L + i] = c2 * (a + b - d0)
        for i in range(nq):
            M[r, 2 * L + i] = Sq[r, i]
    return mean, tria(M)


@njit(cache=True, error_model="numpy")
def update_factor(
    S: np.ndarray, Y: np.ndarray, y: np.ndarray, Sn: np.ndarray, h: float, downdate: bool = False,
    gain_map: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Additive-noise measurement update (1.4 with 1.5 and the Joseph-QR of 1.6).

    ``downdate=True`` uses the thesis form S+ = cholupdate(S-, K Sy, -1) instead,
    falling back to the Joseph-QR factor when a pivot fails. ``gain_map`` (n, n)
    maps the gain, K' = G K: a diagonal of 0/1 leaves consider states alone (3.3),
    a projector keeps only one direction of a block (the heading's yaw); the
    Joseph-QR factor stays exact for that suboptimal gain, the downdate does not,
    so it is not used.

    Args:
        S: (n, n) prior factor; sigma points were drawn as x (+) [0, +hS, -hS].
        Y: (2n+1, ny) observation of each sigma point.
        y: (ny,) measurement (already unwrapped near Y[0] for angles).
        Sn: (ny, ny) measurement-noise factor.
        h: CDKF step.

    Returns:
        (dx = K nu (n,), posterior S (n, n), nu (ny,), Sy (ny, ny), K (n, ny)).
    """
    n = S.shape[0]
    npts, ny = Y.shape
    w0m, wim, c1, c2 = cdkf_weights(n, h)
    nu = np.empty(ny)
    C = np.empty((ny, n))
    Dm = np.empty((ny, n))
    for r in range(ny):
        acc = 0.0
        for i in range(1, npts):
            acc += Y[i, r]
        nu[r] = y[r] - (w0m * Y[0, r] + wim * acc)
        y0 = 2.0 * Y[0, r]
        for i in range(n):
            a = Y[1 + i, r]
            b = Y[1 + n + i, r]
            C[r, i] = c1 * (a - b)
            Dm[r, i] = c2 * (a + b - y0)
    # A measurement linear in the state has D = 0 up to rounding; its columns then
    # add < 1e-24 relative variance, so they are left out of both QRs.
    cmax = 0.0
    dmax = 0.0
    for r in range(ny):
        for i in range(n):
            cmax = max(cmax, abs(C[r, i]))
            dmax = max(dmax, abs(Dm[r, i]))
    nd = n if dmax > 1e-12 * cmax else 0
    My = np.empty((ny, n + nd + ny))
    for r in range(ny):
        for i in range(n):
            My[r, i] = C[r, i]
        for i in range(nd):
            My[r, n + i] = Dm[r, i]
        for i in range(ny):
            My[r, n + nd + i] = Sn[r, i]
    Sy = tria(My)
    # P_xy = S C^T: the state-perturbed columns only (1.4-4); S is lower triangular.
    PxyT = np.zeros((ny, n))
    for r in range(ny):
        for i in range(n):
            acc = 0.0
            for j in range(i + 1):
                acc += S[i, j] * C[r, j]
            PxyT[r, i] = acc
    KT = backward_solve_t(Sy, forward_solve(Sy, PxyT))
    if gain_map is not None:
        downdate = False
        mapped = np.empty((ny, n))
        for r in range(ny):
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += gain_map[i, j] * KT[r, j]
                mapped[r, i] = acc
        KT = mapped
    dx = np.zeros(n)
    for i in range(n):
        for r in range(ny):
            dx[i] += KT[r, i] * nu[r]
    if downdate:
        S_dd, ok = cholupdate_down(S, KT.T @ Sy)
        if ok:
            return dx, S_dd, nu, Sy, KT.T.copy()
    Mx = np.empty((n, n + ny + nd))
    for i in range(n):
        for j in range(n):
            kc = 0.0
            for r in range(ny):
                kc += KT[r, i] * C[r, j]
            Mx[i, j] = S[i, j] - kc
        for j in range(nd):
            kd = 0.0
            for r in range(ny):
                kd += KT[r, i] * Dm[r, j]
            Mx[i, n + ny + j] = kd
        for j in range(ny):
            acc = 0.0
            for r in range(ny):
                acc += KT[r, i] * Sn[r, j]
            Mx[i, n + j] = acc
    return dx, tria(Mx), nu, Sy, KT.T.copy()


@njit(cache=True, error_model="numpy")
def row_sq_norms(Sy: np.ndarray) -> np.ndarray:
    """diag(Sy Sy^T): the innovation variances."""
    ny, m = Sy.shape
    out = np.zeros(ny)
    for r in range(ny):
        for c in range(m):
            out[r] += Sy[r, c] * Sy[r, c]
    return out


@njit(cache=True, error_model="numpy")
def nis(Sy: np.ndarray, nu: np.ndarray) -> float:
    """Normalised innovation squared nu^T (Sy Sy^T)^-1 nu via one triangular solve."""
    e = forward_solve(Sy, nu.reshape(-1, 1).copy())
    return float(np.sum(e * e))


def _vec_add(x: np.ndarray, d: np.ndarray) -> np.ndarray:
    return x + d


def _vec_sub(x1: np.ndarray, x0: np.ndarray) -> np.ndarray:
    return x1 - x0


class SrCdkf:
    """Generic SR-CDKF on Python callables, built on the compiled kernels.

    For filters whose models are not compiled (tests, prototypes); the INS filter
    calls the same kernels from compiled code.

    Args:
        x: initial state.
        S: initial lower-triangular covariance factor (n, n) in the error space.
        boxplus: ``x (+) delta`` (default vector addition).
        boxminus: ``x1 (-) x0`` (default vector subtraction).
        h: CDKF step, sqrt(3) by default.
    """

    def __init__(
        self,
        x: np.ndarray,
        S: np.ndarray,
        boxplus: Callable[[np.ndarray, np.ndarray], np.ndarray] = _vec_add,
        boxminus: Callable[[np.ndarray, np.ndarray], np.ndarray] = _vec_sub,
        h: float = H_STEP,
    ) -> None:
        self.x = np.array(x, dtype=float)
        self.S = np.array(S, dtype=float)
        self.boxplus = boxplus
        self.boxminus = boxminus
        self.h = h

    @property
    def P(self) -> np.ndarray:
        """State covariance S S^T."""
        return self.S @ self.S.T

    def predict(
        self,
        f: Callable[[np.ndarray, np.ndarray], np.ndarray],
        Sv: np.ndarray,
        Sq: np.ndarray | None = None,
    ) -> None:
        """Time update with augmented noise (1.3).

        Args:
            f: ``f(x, v) -> x+`` with v the non-additive process noise.
            Sv: (nv, nv) factor of v (augmented into the sigma points).
            Sq: (n, nq) factor of additive process noise, or None.
        """
        n = self.S.shape[0]
        nv = Sv.shape[0]
        Sa = np.zeros((n + nv, n + nv))
        Sa[:n, :n] = self.S
        Sa[n:, n:] = Sv
        Z = sigma_deltas(Sa, self.h)
        props = [f(self.boxplus(self.x, z[:n]), z[n:]) for z in Z]
        D = np.array([self.boxminus(p, props[0]) for p in props])
        Sq = np.zeros((n, 0)) if Sq is None else np.asarray(Sq, dtype=float)
        mean, self.S = predict_factor(D, np.ascontiguousarray(Sq), self.h)
        self.x = self.boxplus(props[0], mean)

    def update(
        self, h_fn: Callable[[np.ndarray], np.ndarray], y: np.ndarray, Sn: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Measurement update with additive noise (1.4, 1.5).

        Args:
            h_fn: observation model ``h(x) -> (ny,)``.
            y: measurement (ny,).
            Sn: measurement-noise factor (ny, ny).

        Returns:
            (innovation nu, innovation factor Sy).
        """
        Z = sigma_deltas(self.S, self.h)
        Y = np.array([np.atleast_1d(h_fn(self.boxplus(self.x, z))) for z in Z], dtype=float)
        dx, self.S, nu, Sy, _ = update_factor(
            self.S, Y, np.atleast_1d(np.asarray(y, dtype=float)), np.asarray(Sn, dtype=float), self.h
        )
        self.x = self.boxplus(self.x, dx)
        return nu, Sy
