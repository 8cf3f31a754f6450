"""How dense the autopilot's IMU stream really is, said when it is sparser than asked.

The filter integrates whatever intervals arrive (`convert.Converter`), but a
user reading the estimate should know it comes from 45 Hz with 0.3 s holes
rather than the 250 Hz asked for: a loaded autopilot, or one that grants less.
Measured on the autopilot's clock over windows of `WINDOW_S` (new sample times
only, so a replay says the same), and said when the state changes.
"""

from __future__ import annotations

#: Autopilot time each rate is measured over, s.
WINDOW_S = 5.0
#: A stream below this fraction of the asked rate is sparse.
SPARSE_FRACTION = 0.8


class ImuRate:
    """New IMU times per window and the longest interval between them.

    Args:
        asked_hz: the rate the companion asks the autopilot for.
    """

    def __init__(self, asked_hz: float) -> None:
        self.asked_hz = asked_hz
        self.rate_hz: float | None = None  # the last full window's
        self.longest_s = 0.0  # the last full window's longest interval
        self.sparse = False
        self.reset()

    def reset(self) -> None:
        """Start measuring again (after a filter restart)."""
        self._t0: float | None = None
        self._last = 0.0
        self._n = 0
        self._longest = 0.0

    def observe(self, t_s: float) -> str | None:
        """Note one new IMU time; returns what to say when the stream turns sparse, or dense again."""
        if self._t0 is None:
            self._t0 = self._last = t_s
            return None
        self._longest = max(self._longest, t_s - self._last)
        self._last = t_s
        self._n += 1
        span = t_s - self._t0
        if span < WINDOW_S:
            return None
        self.rate_hz, self.longest_s = self._n / span, self._longest
        self._t0, self._n, self._longest = t_s, 0, 0.0
        sparse = self.rate_hz < SPARSE_FRACTION * self.asked_hz
        if sparse == self.sparse:
            return None
        self.sparse = sparse
        if sparse:
            return (f"imu: {self.rate_hz:.0f} Hz of new samples, {self.asked_hz:.0f} Hz asked (longest interval"
                    f" {self.longest_s * 1e3:.0f} ms): integrated through the gaps")
        return f"imu: {self.rate_hz:.0f} Hz of new samples again"
