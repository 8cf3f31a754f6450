"""The range-finder monitor (hagl): tracks the ground, flags a glitch, not a slow drift."""

import dataclasses

from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.samples import RangeSample


def _hagl_verdicts(flight, offset_m) -> list[tuple[float, bool, float]]:
    """(t, rejected, test ratio) of every in-flight range, each moved by ``offset_m(t)``."""
    est = Estimator()
    out = []
    for s in flight.samples:
        if isinstance(s, RangeSample):
            s = dataclasses.replace(s, distance_m=s.distance_m + offset_m(s.t_s))
        est.handle(s)
        if isinstance(s, RangeSample) and s.valid and s.t_s > 12.0:  # climbed and circling
            a = est.aid["hagl"]
            out.append((s.t_s, a.rejected, float(a.test_ratio[0])))
    return out


def test_a_slowly_drifting_ground_is_followed_without_alarms(nominal_flight):
    # The ground rises 0.5 m over the flight: what a drifting vertical datum looks like.
    verdicts = _hagl_verdicts(nominal_flight, lambda t: -0.5 * t / 40.0)
    assert len(verdicts) > 1000
    assert max(tr for _, _, tr in verdicts) < 0.5


def test_a_range_glitch_is_rejected_and_the_monitor_recovers(nominal_flight):
    glitch = (25.0, 25.2)
    verdicts = _hagl_verdicts(nominal_flight, lambda t: 1.5 if glitch[0] <= t < glitch[1] else 0.0)
    during = [rej for t, rej, _ in verdicts if glitch[0] <= t < glitch[1]]
    after = [rej for t, rej, _ in verdicts if t > glitch[1] + 0.5]
    assert during and all(during)
    assert after and not any(after)
