"""Behaviour of the aiding sources on synthetic flights that provoke it (GPS resets, gating)."""

import dataclasses

import numpy as np
import pytest

from tests.nav.synth import SynthOptions, make_flight
from vehicle_sim.nav import state as st
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.samples import BaroSample, GpsSample


@pytest.fixture(scope="module")
def hover_flight():
    """30 s: 6 s still, take-off to 5 m, circling; no flow (height from baro and GPS only)."""
    return make_flight(SynthOptions(duration_s=30.0, seed=4, flow=False))


def _fly_with_position_error(flight, kind: str, t_kick_s: float, error_ned_m: tuple[float, float, float]):
    """Run the flight, pushing the estimate's position by ``error_ned_m`` at ``t_kick_s``.

    Returns the estimator, the baro datum just before the GPS reset and after it,
    and the (t, fused) baro record after the reset.
    """
    est = Estimator(kind=kind)
    kicked = False
    reset_t = None
    offset_before = offset_after = float("nan")
    baro_after: list[tuple[float, bool]] = []
    for s in flight.samples:
        if not kicked and s.t_s >= t_kick_s and est.aligned:
            x = est.filt.x.copy()
            x[st.POS] += error_ned_m
            est.filt.x = x
            kicked = True
        offset = est.baro.offset_m
        est.handle(s)
        if isinstance(s, GpsSample) and reset_t is None and "reset (rejected too long)" in est.aid["gps_p"].reason:
            reset_t, offset_before, offset_after = s.t_s, offset, est.baro.offset_m
        if isinstance(s, BaroSample) and reset_t is not None:
            baro_after.append((s.t_s, est.aid["baro"].fused))
    return est, reset_t, offset_before, offset_after, baro_after


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_a_gps_height_reset_moves_the_estimate_not_the_baro_datum(hover_flight, kind):
    est, reset_t, before, after, baro = _fly_with_position_error(hover_flight, kind, 9.0, (30.0, 0.0, 15.0))
    assert reset_t is not None, "the 30 m / 15 m position error never made GPS reset"
    assert after == before  # the baro still measures the same height: its datum stays
    fused = np.array([f for t, f in baro if t > reset_t + 1.0])
    assert fused.size > 50 and fused.mean() > 0.9  # so the baro fuses again right after the reset
    k = np.searchsorted(hover_flight.t_s, est.t_s)
    assert abs(est.filt.x[st.I_POS + 2] - hover_flight.pos_ned_m[k, 2]) < 1.5  # origin: a noisy fix


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
@pytest.mark.parametrize("jump", [(10.0, 20.0, 500.0, 0.0), (10.0, 20.0, 0.0, -50.0)], ids=["500m-north", "50m-up"])
def test_a_gps_jump_for_10_s_is_rejected_and_never_followed(kind, jump):
    """Issue #21 item 10: a reset after rejection needs the GPS consistent with itself and the IMU.

    Before, the estimate reset onto the jumped fixes after 7 s (moved 499 m / 50 m).
    Now the fixes' displacement over the rejection window disagrees with their own
    velocity and the INS, so the reset is refused and the estimate stays on truth.
    """
    flight = make_flight(SynthOptions(duration_s=26.0, seed=4, flow=False, gps_jump=jump))
    est = Estimator(kind=kind)
    fixes, rows = [], []
    for s in flight.samples:
        est.handle(s)
        if isinstance(s, GpsSample) and est.aligned:
            fixes.append((s.t_pps_s, est.aid["gps_p"]))
        elif est.aligned and type(s).__name__ == "ImuSample":
            rows.append((s.t_s, *est.filt.x[st.POS]))
    rows = np.array(rows)
    truth = np.stack([np.interp(rows[:, 0], flight.t_s, flight.pos_ned_m[:, i]) for i in range(3)], axis=1)
    err = np.abs(rows[:, 1:] - truth)[rows[:, 0] > 8.0]
    assert np.max(np.linalg.norm(err[:, :2], axis=1)) < 3.0  # before: 500 m after the reset at 17 s
    assert np.max(err[:, 2]) < 3.0  # before: 50 m
    assert any("reset refused" in a.reason for t, a in fixes if 17.5 < t < 20.0)
    after = [a for t, a in fixes if t > 21.0]
    assert after and all(a.fused for a in after)  # fused again once the jump is over


def _run(samples, kind: str, kick_t_s: float | None = None, kick_ned_m=(0.0, 0.0, 0.0)):
    """Feed samples; record (t, gps_p status) per fix and (t, estimated down) per IMU sample."""
    est = Estimator(kind=kind)
    fixes, downs = [], []
    for s in samples:
        if kick_t_s is not None and s.t_s >= kick_t_s and est.aligned:
            x = est.filt.x.copy()
            x[st.POS] += kick_ned_m
            est.filt.x = x
            kick_t_s = None
        est.handle(s)
        if isinstance(s, GpsSample) and est.aligned:
            fixes.append((s.t_s, est.aid["gps_p"]))
        elif est.aligned and type(s).__name__ == "ImuSample":
            downs.append((s.t_s, float(est.filt.x[st.I_POS + 2])))
    return est, fixes, np.array(downs)


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_a_bad_height_keeps_the_horizontal_fix_and_gives_way_to_baro_and_gps(hover_flight, kind):
    est, fixes, downs = _run(hover_flight.samples, kind, 9.0, (0.0, 0.0, 15.0))
    after = [a for t, a in fixes if t > 9.3]
    assert not any(a.rejected for a in after)  # the horizontal part is never lost to the down error
    assert any("horizontal fused, down rejected" in a.reason for a in after)
    truth_d = np.interp(downs[:, 0], hover_flight.t_s, hover_flight.pos_ned_m[:, 2])
    late = downs[:, 0] > 9.0 + 3.0  # baro and GPS agreed against it: the height reset within 3 s
    assert np.max(np.abs(downs[late, 1] - truth_d[late])) < 1.5


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_a_gps_height_error_alone_does_not_move_the_estimate_off_the_baro(hover_flight, kind):
    bad = [dataclasses.replace(s, alt_amsl_m=s.alt_amsl_m + 20.0) if isinstance(s, GpsSample)
           and 12.0 <= s.t_pps_s < 16.0 else s for s in hover_flight.samples]
    est, fixes, downs = _run(bad, kind)
    during = [a for t, a in fixes if 12.2 <= t < 16.0]
    assert during and all(a.fused and "down rejected" in a.reason for a in during)
    truth_d = np.interp(downs[:, 0], hover_flight.t_s, hover_flight.pos_ned_m[:, 2])
    assert np.max(np.abs(downs[:, 1] - truth_d)[downs[:, 0] > 8.0]) < 1.5  # the baro keeps the height
