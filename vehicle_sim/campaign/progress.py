"""The campaign's progress line on stderr: runs done / failed / remaining, the rate and the time left.

On a terminal the line redraws in place (at most every `REDRAW_S`); into a
file or pipe it prints one line per `LOG_EVERY_S`, so a log stays short.
The clock is injected so that tests can drive it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

BAR_WIDTH = 24
REDRAW_S = 0.5
LOG_EVERY_S = 30.0


def _duration(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}h{s // 60 % 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class Progress:
    """Counts finished runs of a campaign and shows them.

    Args:
        total: the runs this call flies (already-recorded ones excluded).
        label: the line's prefix.
        stream: where to write (default stderr).
        clock: monotonic seconds (default `time.monotonic`).
    """

    def __init__(self, total: int, label: str, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total = total
        self.label = label
        self.done = 0
        self.failed = 0
        self._stream = stream or sys.stderr
        self._clock = clock
        self._t0 = clock()
        self._tty = self._stream.isatty()
        self._last = -float("inf")
        self._shown: tuple[int, int] | None = None

    def line(self) -> str:
        """The current progress text."""
        finished = self.done + self.failed
        elapsed = self._clock() - self._t0
        filled = BAR_WIDTH * finished // self.total if self.total else BAR_WIDTH
        rate = finished / elapsed * 60.0 if elapsed > 0 and finished else 0.0
        left = f", {_duration((self.total - finished) / rate * 60.0)} left" if rate else ""
        return (f"{self.label} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {self.done} done, {self.failed} failed, "
                f"{self.total - finished} remaining, {rate:.1f} runs/min{left} ({_duration(elapsed)})")

    def update(self, done: int = 0, failed: int = 0) -> None:
        """Count `done` finished and `failed` failed runs and redraw when due."""
        self.done += done
        self.failed += failed
        now = self._clock()
        if now - self._last >= (REDRAW_S if self._tty else LOG_EVERY_S):
            self._show()
            self._last = now

    def close(self) -> None:
        """The final line (unless it is already showing)."""
        if self._shown != (self.done, self.failed):
            self._show()
        if self._tty:
            self._stream.write("\n")
        self._stream.flush()

    def _show(self) -> None:
        self._shown = (self.done, self.failed)
        self._stream.write(("\r\x1b[K" if self._tty else "") + self.line() + ("" if self._tty else "\n"))
        self._stream.flush()
