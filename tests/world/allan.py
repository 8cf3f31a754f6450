"""Overlapping Allan deviation (IEEE-952), for the sensor-noise tests."""

from __future__ import annotations

import numpy as np


def overlapping_adev(y: np.ndarray, rate_hz: float, taus_s: np.ndarray) -> np.ndarray:
    """Overlapping Allan deviation of a rate-like series y sampled at rate_hz, at each tau.

    Args:
        y: samples, shape (n,) or (n, k) (columns treated separately).
        rate_hz: sample rate.
        taus_s: cluster times, s (rounded to whole samples).

    Returns:
        ADEV, shape (len(taus_s),) or (len(taus_s), k).
    """
    theta = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(y, axis=0)]) / rate_hz
    out = []
    for tau in taus_s:
        m = int(round(tau * rate_hz))
        d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
        t = m / rate_hz
        out.append(np.sqrt(np.mean(d * d, axis=0) / (2.0 * t * t)))
    return np.array(out)
