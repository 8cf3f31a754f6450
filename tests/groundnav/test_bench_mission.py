"""The mission benchmark: 500 items over loopback UDP in under a second."""

from __future__ import annotations

import math

from groundnav.bench.mission import measure, upload_over_loopback


def test_500_item_upload_over_loopback_takes_under_a_second():
    figures = measure()
    assert set(figures) == {"mission_upload_500_s"}
    assert math.isfinite(figures["mission_upload_500_s"])
    assert 0.0 < figures["mission_upload_500_s"] < 1.0


def test_loopback_upload_delivers_every_item_intact():
    elapsed_s, intact = upload_over_loopback(3)
    assert intact and elapsed_s > 0.0
