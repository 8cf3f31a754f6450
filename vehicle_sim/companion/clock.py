"""The autopilot's clock: reboot detection and the TIMESYNC offset to the companion's.

The filter runs on the autopilot's own boot clock (every sensor message's
``time_usec`` / ``time_boot_ms``), so link jitter never reaches it. Two things
need more than that:

- a reboot sets that clock back to 0: `RebootDetector` calls it one when
  `CONFIRM_MESSAGES` messages in a row are more than `BACK_S` behind the latest
  time seen (one stale, reordered message is not a reboot);
- ODOMETRY must carry the companion's time (PX4 maps it onto its own with its
  TIMESYNC estimate), so `TimeSync` estimates the offset from TIMESYNC round
  trips, as PX4's ``Timesync`` does: the round trip's midpoint, the fastest
  round trips trusted most, filtered.
"""

from __future__ import annotations

import math

#: A message this far behind the latest autopilot time is evidence of a reboot, s.
BACK_S = 1.0
#: Consecutive such messages that make a reboot.
CONFIRM_MESSAGES = 3
#: Round trips longer than this say nothing useful about the offset, s.
MAX_RTT_S = 0.1
#: Weight of a new offset sample once converged (PX4 uses 0.05 to 0.003).
OFFSET_GAIN = 0.05
#: Round trips before the offset counts as converged.
CONVERGED_AFTER = 5


class RebootDetector:
    """Watches the autopilot's message times for a clock that went back."""

    def __init__(self) -> None:
        self.latest_s = -math.inf
        self._behind = 0

    def observe(self, t_s: float) -> bool:
        """Note one message's autopilot time; True when it confirms a reboot."""
        if t_s < self.latest_s - BACK_S:
            self._behind += 1
            if self._behind < CONFIRM_MESSAGES:
                return False
            self.latest_s, self._behind = t_s, 0
            return True
        self._behind = 0
        if t_s > self.latest_s:
            self.latest_s = t_s
        return False


class TimeSync:
    """Offset of the autopilot's clock from the companion's, from TIMESYNC exchanges.

    Sans-IO: `request` makes our probe's fields, `on_timesync` takes any
    TIMESYNC from the autopilot and returns the answer to send to one of its own
    probes (or None).
    """

    def __init__(self) -> None:
        self.offset_s: float | None = None  # autopilot time - companion time
        self.rtt_s: float | None = None
        self.samples = 0

    @staticmethod
    def request(now_s: float) -> tuple[int, int]:
        """(tc1, ts1) of a probe sent at companion time `now_s`."""
        return 0, int(now_s * 1e9)

    def on_timesync(self, tc1: int, ts1: int, now_s: float) -> tuple[int, int] | None:
        """Handle a TIMESYNC from the autopilot at companion time `now_s`.

        Returns:
            (tc1, ts1) of our answer when it is the autopilot's probe; None for an answer to ours.
        """
        if tc1 == 0:
            return int(now_s * 1e9), ts1
        sent_s = ts1 * 1e-9
        rtt = now_s - sent_s
        if not 0.0 <= rtt <= MAX_RTT_S:
            return None  # not ours, or too slow to say anything
        offset = tc1 * 1e-9 - (sent_s + now_s) / 2.0
        if self.offset_s is None or abs(offset - self.offset_s) > 1.0:  # first, or the autopilot rebooted
            self.offset_s, self.samples = offset, 0
        else:
            gain = 1.0 / (self.samples + 1) if self.samples < CONVERGED_AFTER else OFFSET_GAIN
            self.offset_s += gain * (offset - self.offset_s)
        self.samples += 1
        self.rtt_s = rtt
        return None

    @property
    def converged(self) -> bool:
        """True once enough round trips agree."""
        return self.samples >= CONVERGED_AFTER

    def to_companion_s(self, t_autopilot_s: float) -> float:
        """An autopilot time on the companion's clock (unchanged until the first round trip)."""
        return t_autopilot_s if self.offset_s is None else t_autopilot_s - self.offset_s
