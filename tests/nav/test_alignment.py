"""Alignment on real-vehicle conditions, with synthetic still streams (no world needed)."""

import math

import numpy as np
import pytest

from tests.nav.synth import FIELD_NED_G
from vehicle_sim.nav import state as st
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.ins import GRAVITY_MPS2, quat_to_dcm, quat_to_euler
from vehicle_sim.quat import quat_from_euler
from vehicle_sim.samples import ImuSample, MagSample

ROLL, PITCH, YAW = math.radians(5.0), math.radians(-3.0), math.radians(30.0)


def _still_stream(duration_s=8.0, accel_scale=1.0, accel_vib=0.0, gyro_vib=0.0, rate_z=0.0, seed=0):
    """A vehicle standing at (ROLL, PITCH, YAW): 50 Hz IMU (as the real logs), 10 Hz mag, no GPS."""
    rng = np.random.default_rng(seed)
    R = np.empty((3, 3))
    quat_to_dcm(quat_from_euler(ROLL, PITCH, YAW), R)
    f = R.T @ np.array([0.0, 0.0, -GRAVITY_MPS2]) * accel_scale
    m = R.T @ FIELD_NED_G
    out = []
    for k in range(1, int(duration_s / 0.02) + 1):
        t = 0.02 * k
        out.append(ImuSample(t, 0.02, rng.normal(0.0, gyro_vib, 3) + np.array([0.0, 0.0, rate_z]),
                             f + rng.normal(0.0, accel_vib, 3)))
        if k % 5 == 0:
            out.append(MagSample(t, m + rng.normal(0.0, 0.002, 3)))
    return out


def _align(samples, kind="srcdkf"):
    est = Estimator(kind=kind)
    for s in samples:
        est.handle(s)
        if est.aligned:
            return est, s.t_s
    return est, None


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_a_miscalibrated_accelerometer_aligns_and_starts_its_bias_on_the_scale_error(kind):
    est, t_aligned = _align(_still_stream(accel_scale=0.9), kind)  # |f| 8.83 m/s^2, as 20150331_83.BIN
    assert t_aligned is not None and t_aligned <= 6.0, est.alignment.waiting_reason  # 5 s waiting for an origin
    roll, pitch, _ = quat_to_euler(est.filt.x[st.QUAT])
    assert abs(roll - ROLL) < math.radians(0.2) and abs(pitch - PITCH) < math.radians(0.2)
    # The 0.98 m/s^2 shortfall along the measured vertical is the initial bias, inside the limit.
    R = np.empty((3, 3))
    quat_to_dcm(est.filt.x[st.QUAT], R)
    b_down = (R @ est.filt.x[st.BA])[2]
    assert b_down == pytest.approx(0.1 * GRAVITY_MPS2, rel=0.02)


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_motors_running_from_the_first_sample_still_align(kind):
    # 20141106_gps_issues.BIN: |f| 10.2 +- 0.5 m/s^2, rates ~0.2 rad/s, never a quiet second.
    est, t_aligned = _align(_still_stream(accel_scale=1.04, accel_vib=0.5, gyro_vib=0.2, seed=1), kind)
    assert t_aligned is not None and t_aligned <= 6.0, est.alignment.waiting_reason
    roll, pitch, yaw = quat_to_euler(est.filt.x[st.QUAT])
    assert abs(roll - ROLL) < math.radians(1.0) and abs(pitch - PITCH) < math.radians(1.0)
    declination = math.atan2(FIELD_NED_G[1], FIELD_NED_G[0])  # no origin: the default declination 0 is used
    assert abs(yaw - (YAW - declination)) < math.radians(3.0)


def test_a_turning_vehicle_does_not_align_and_says_why():
    est, t_aligned = _align(_still_stream(rate_z=0.1))
    assert t_aligned is None
    assert est.alignment.waiting_reason.startswith("alignment: turning, |mean rate| 0.100 rad/s")


@pytest.mark.parametrize("kind", ["srcdkf", "ekf"])
def test_without_magnetometer_the_reason_names_it_then_the_alignment_is_tilt_only(kind):
    imu = [s for s in _still_stream() if isinstance(s, ImuSample)]
    est, t_aligned = _align([s for s in imu if s.t_s < 2.9], kind)
    assert t_aligned is None
    assert est.alignment.waiting_reason == ("alignment: 0 magnetometer samples in the window, needs 3"
                                            " (tilt-only after 3.0 s without any)")
    est, t_aligned = _align(imu, kind)  # no wait for the origin either: no declination to look up
    assert t_aligned == pytest.approx(3.0, abs=0.05)
    assert est.alignment.waiting_reason.startswith("aligned tilt-only (no magnetometer)")
    assert est.awaiting_heading and est.mag.field_ref_ned_gauss is None
    roll, pitch, _ = quat_to_euler(est.filt.x[st.QUAT])
    assert abs(roll - ROLL) < math.radians(0.2) and abs(pitch - PITCH) < math.radians(0.2)
