"""Reboot detection and the TIMESYNC offset (vehicle_sim/companion/clock.py)."""

from __future__ import annotations

import pytest

from vehicle_sim.companion.clock import CONFIRM_MESSAGES, RebootDetector, TimeSync


def test_one_stale_message_is_not_a_reboot_but_a_clock_back_to_zero_is():
    d = RebootDetector()
    for t in (100.0, 100.01, 100.02):
        assert not d.observe(t)
    assert not d.observe(50.0)  # one late, reordered message
    assert not d.observe(100.03)
    verdicts = [d.observe(0.01 * k) for k in range(CONFIRM_MESSAGES)]
    assert verdicts == [False] * (CONFIRM_MESSAGES - 1) + [True]
    assert not d.observe(0.05)  # the new epoch goes on normally


def test_timesync_offset_is_the_round_trip_midpoint_and_answers_the_autopilots_probes():
    ts = TimeSync()
    offset = 1234.5  # autopilot ahead of the companion
    for k in range(10):
        sent = 10.0 + k
        tc1, ts1 = ts.request(sent)
        assert tc1 == 0
        reply_at = sent + 0.004
        ts.on_timesync(int((sent + 0.002 + offset) * 1e9), ts1, reply_at)
    assert ts.converged
    assert ts.offset_s == pytest.approx(offset, abs=1e-6)
    assert ts.to_companion_s(offset + 20.0) == pytest.approx(20.0, abs=1e-6)
    assert ts.on_timesync(0, 777, 30.0) == (30_000_000_000, 777)  # their probe: our time, their ts1 back


def test_timesync_ignores_slow_or_foreign_round_trips():
    ts = TimeSync()
    assert ts.on_timesync(5, int(1e9), 3.0) is None  # a 2 s round trip
    assert ts.offset_s is None
