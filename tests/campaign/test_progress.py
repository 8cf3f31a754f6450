"""The progress line: runs done / failed / remaining and the rate, on an injected clock."""

from __future__ import annotations

from vehicle_sim.campaign.progress import Progress


class _Stream:
    def __init__(self):
        self.text = ""

    def write(self, s):
        self.text += s

    def flush(self):
        pass

    def isatty(self):
        return False


def test_progress_counts_done_failed_remaining_and_the_rate():
    now = [0.0]
    out = _Stream()
    p = Progress(10, "campaign t", out, clock=lambda: now[0])
    now[0] = 60.0
    p.update(done=2)
    p.update(failed=1)
    line = p.line()
    assert "2 done, 1 failed, 7 remaining, 3.0 runs/min, 2m20s left" in line
    p.close()
    assert out.text.count("\n") == 2  # one logged line per 30 s into a file, and the last


def test_the_last_line_is_not_repeated():
    now = [0.0]
    out = _Stream()
    p = Progress(2, "c", out, clock=lambda: now[0])
    now[0] = 31.0
    p.update(done=2)
    now[0] = 32.0
    p.close()
    assert out.text.count("\n") == 1 and "2 done" in out.text
