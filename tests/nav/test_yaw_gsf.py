"""Heading from GPS velocity (aiding/yaw_gsf.py) and its two users: the tilt-only alignment and the yaw reset."""

import math

import numpy as np
import pytest

from tests.nav.synth import SynthOptions, make_flight
from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding.yaw_gsf import YawGsf
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.ins import quat_to_euler, wrap_pi
from vehicle_sim.samples import GpsSample, ImuSample, MagSample

TRUE_GYRO_BIAS, TRUE_ACCEL_BIAS = (0.004, -0.003, 0.002), (0.05, -0.04, 0.03)  # SynthOptions' defaults


@pytest.fixture(scope="module")
def circling():
    """30 s: 6 s still, then take-off into a circle at 4 m/s on 8 m (2 m/s^2 centripetal); no compass used."""
    return make_flight(SynthOptions(duration_s=30.0, seed=7, speed_mps=4.0, flow=False))


def _true_yaw(flight, t_s: float) -> float:
    k = min(int(np.searchsorted(flight.t_s, t_s)), len(flight.t_s) - 1)
    return quat_to_euler(flight.q_wxyz[k])[2]


def test_the_bank_picks_the_heading_from_gps_velocity_after_a_few_manoeuvres(circling):
    gsf = YawGsf(NavConfig())
    x = np.zeros(st.N_STATES)
    x[st.BA], x[st.BG] = TRUE_ACCEL_BIAS, TRUE_GYRO_BIAS
    verdicts = []
    for s in circling.samples:
        if isinstance(s, ImuSample):
            x[st.QUAT] = circling.q_wxyz[min(int(np.searchsorted(circling.t_s, s.t_s)), len(circling.t_s) - 1)]
            gsf.add_imu(s.t_s, x, np.asarray(s.gyro_rad_s), np.asarray(s.accel_mps2), s.dt_s)
        elif isinstance(s, GpsSample):
            gsf.add_gps(s.t_pps_s, np.asarray(s.vel_ned_mps), 0.3)
            verdicts.append((s.t_s, gsf.heading_rad(), gsf.yaw_now_rad()))
    # standing still, every hypothesis explains the GPS equally well: no heading
    assert all(h is None for t, h, _ in verdicts if t < 7.0)
    converged = [(t, h) for t, h, _ in verdicts if h is not None]
    assert converged and converged[0][0] < 20.0  # two thirds of a turn
    errors = [abs(math.degrees(wrap_pi(h - _true_yaw(circling, t)))) for t, h in converged]
    assert max(errors) < 5.0 and max(errors[-10:]) < 2.0, errors


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_without_a_compass_the_filter_aligns_tilt_only_and_takes_its_heading_from_gps(circling, kind):
    est = Estimator(kind=kind)
    t_aligned = t_heading = None
    held = []
    for s in circling.samples:
        if isinstance(s, MagSample):
            continue
        est.handle(s)
        if est.aligned and t_aligned is None:
            t_aligned = s.t_s
            assert est.alignment.waiting_reason.startswith("aligned tilt-only (no magnetometer)")
        if isinstance(s, GpsSample) and est.aligned and est.awaiting_heading:
            held.append(est.aid["gps_p"].reason)
        if t_heading is None and est.aligned and not est.awaiting_heading:
            t_heading = s.t_s
    assert t_aligned is not None and t_aligned <= NavConfig().align_wait_mag_s + 0.1
    assert held and all(r.startswith("gps: held back until the heading is known (yaw gsf") for r in held)
    assert t_heading is not None and t_heading < 22.0
    yaw_err = abs(math.degrees(wrap_pi(quat_to_euler(est.filt.x[st.QUAT])[2] - _true_yaw(circling, est.t_s))))
    assert yaw_err < 5.0
    assert est.aid["gps_p"].fused and est.aid["gps_v"].fused


def _fly(flight, kick_yaw_at_s: float | None = None, kind: str = "ekf", cfg: NavConfig | None = None):
    """Fly the synthetic stream; optionally turn the estimate's yaw by 60 deg once (a wrong heading)."""
    est = Estimator(kind=kind, config=cfg)
    reasons, after = [], []
    for s in flight.samples:
        if kick_yaw_at_s is not None and est.aligned and s.t_s >= kick_yaw_at_s:  # kept in the delay buffer
            est.reset_yaw(quat_to_euler(est.filt.x[st.QUAT])[2] + math.radians(60.0), math.radians(1.0))
            kick_yaw_at_s = None
        est.handle(s)
        if isinstance(s, MagSample) and est.aligned:
            reasons.append((s.t_s, est.aid["mag"].reason))
        elif isinstance(s, GpsSample) and any(r == "heading: yaw reset to magnetometer" for _, r in reasons):
            after.append(est.aid["gps_p"].reason)
    return est, reasons, after


def test_a_disturbed_field_rejected_for_long_does_not_reset_the_yaw_against_gps_velocity():
    # 0.25 G along body x from 14 s: the heading is rejected for longer than mag_reset_after_s,
    # but the GPS-velocity heading (converged in the circle by then) says the field is wrong.
    flight = make_flight(SynthOptions(duration_s=30.0, seed=5, speed_mps=4.0, flow=False,
                                      mag_disturb=(14.0, 30.0, 0.25)))
    est, reasons, _ = _fly(flight)
    assert not any(r == "heading: yaw reset to magnetometer" for _, r in reasons)
    refused = [r for _, r in reasons if r.startswith("heading: rejected too long, no yaw reset")]
    assert refused and "GPS-velocity heading is" in refused[-1]
    yaw_err = abs(math.degrees(wrap_pi(quat_to_euler(est.filt.x[st.QUAT])[2] - _true_yaw(flight, est.t_s))))
    assert yaw_err < 5.0


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_a_yaw_reset_the_gps_velocity_heading_agrees_with_keeps_the_gps_delay_buffer(kind):
    # The estimate's yaw is turned 60 deg at 16 s: the (right) field is rejected for long (1 s here, before
    # GPS fusion has turned the yaw back), GPS velocity agrees with it, so the yaw resets to the
    # magnetometer; the delay buffer is kept.
    flight = make_flight(SynthOptions(duration_s=24.0, seed=5, speed_mps=4.0, flow=False))
    est, reasons, after = _fly(flight, kick_yaw_at_s=16.0, kind=kind, cfg=NavConfig(mag_reset_after_s=1.0))
    assert any(r == "heading: yaw reset to magnetometer" for _, r in reasons), reasons[-1]
    assert after and not any("older than the delay buffer" in r for r in after[:3])
    assert est.replayed_windows > 0
