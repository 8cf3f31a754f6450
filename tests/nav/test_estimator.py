"""The Estimator facade: alignment, origin, the door, health summary."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs

from tests.nav.synth import HOME
from vehicle_sim.nav import health
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.ins import attitude_error_rad
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample


def _feed_until(est, flight, t_end_s):
    for s in flight.samples:
        if s.t_s > t_end_s:
            break
        est.handle(s)


def test_static_alignment_recovers_attitude_and_sets_origin(short_flight):
    est = Estimator()
    _feed_until(est, short_flight, 5.0)
    assert est.aligned
    assert est.origin is not None
    assert abs(est.origin.lat_deg - HOME.lat_deg) < 1e-4
    k = np.searchsorted(short_flight.t_s, est.t_s - 1e-9)
    err = attitude_error_rad(est.solution().q_wxyz, short_flight.q_wxyz[k])
    assert np.degrees(np.abs(err[:2])).max() < 1.0
    assert np.degrees(abs(err[2])) < 3.0
    sol = est.solution()
    assert sol.attitude_valid and sol.pos_horiz_valid and sol.healthy


def test_solution_before_alignment_is_flagged_invalid():
    sol = Estimator().solution()
    assert not (sol.attitude_valid or sol.velocity_valid or sol.pos_horiz_valid or sol.pos_vert_valid)
    assert np.allclose(sol.q_wxyz, [1, 0, 0, 0])


def test_unknown_kind_or_mode_is_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="kind"):
        Estimator(kind="ukf")
    with pytest.raises(ValueError, match="attitude"):
        Estimator(attitude="euler")
    with pytest.raises(ValueError, match="error15"):
        Estimator(kind="ekf", attitude="additive16")


def test_status_carries_estimator_status_fields_and_named_values(short_flight):
    est = Estimator()
    _feed_until(est, short_flight, 15.0)
    h = est.status()
    assert h.flags & health.FLAG_ATTITUDE and h.flags & health.FLAG_POS_HORIZ_ABS
    assert h.flags & health.FLAG_POS_HORIZ_REL
    names = h.named_values()
    assert set(names) == {f"{s}_{k}" for s in health.SOURCES for k in ("tr", "inn", "ivar")}
    assert all(len(n) <= 10 for n in names)
    assert all(math.isfinite(v) for v in names.values())
    assert 0 < h.pos_horiz_accuracy_m < 3 and 0 < h.pos_vert_accuracy_m < 3
    assert max(s.test_ratio for s in h.sources.values()) < 1.0  # nothing rejected in a clean flight


def _vec(n):
    return hs.lists(hs.floats(allow_nan=True, allow_infinity=True, width=64), min_size=n, max_size=n).map(np.array)


_garbage = hs.one_of(
    hs.builds(ImuSample, hs.floats(), hs.floats(), _vec(3), _vec(3)),
    hs.builds(MagSample, hs.floats(), _vec(3)),
    hs.builds(BaroSample, hs.floats(), hs.floats(), hs.floats()),
    hs.builds(GpsSample, hs.floats(), hs.floats(), hs.floats(), hs.floats(), hs.floats(), _vec(3),
              hs.integers(0, 6), hs.integers(0, 30), hs.floats(), hs.floats(), hs.floats()),
    hs.builds(FlowSample, hs.floats(), hs.floats(), _vec(2), hs.one_of(hs.none(), _vec(3)),
              hs.integers(0, 255), hs.floats()),
    hs.builds(RangeSample, hs.floats(), hs.floats(), hs.floats(), hs.floats(), hs.booleans()),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(garbage=hs.lists(_garbage, min_size=1, max_size=8))
def test_garbage_samples_never_produce_nan(short_flight, garbage):
    flight = short_flight
    est = Estimator()
    n = 0
    for s in flight.samples:
        est.handle(s)
        n += 1
        if s.t_s > 2.5:
            break
    assert est.aligned
    for g in garbage:
        est.handle(g)
    for s in flight.samples[n : n + 200]:
        est.handle(s)
    sol = est.solution()
    for v in (sol.pos_ned_m, sol.vel_ned_mps, sol.q_wxyz, sol.gyro_bias_rad_s, sol.accel_bias_mps2):
        assert np.all(np.isfinite(v))
    assert math.isfinite(sol.pos_horiz_accuracy_m)
    assert all(math.isfinite(v) for v in est.status().named_values().values())


def test_nan_imu_sample_is_refused_and_counted():
    est = Estimator()
    est.handle(ImuSample(0.004, 0.004, np.array([np.nan, 0, 0]), np.zeros(3)))
    est.handle(MagSample(0.0, np.array([1e9, 0, 0])))
    est.handle("not a sample")
    assert sum(est.refused.values()) == 3
    assert est.status().refused_samples == 3


def test_downdate_update_mode_tracks_the_joseph_qr_mode(short_flight):
    from vehicle_sim.nav.config import NavConfig
    from vehicle_sim.nav.runner import run

    a = run(short_flight.samples, every_n_imu=50)
    b = run(short_flight.samples, every_n_imu=50, config=NavConfig(srcdkf_update="downdate"))
    assert np.abs(a.pos_ned_m - b.pos_ned_m).max() < 1e-3
    assert np.abs(a.cov - b.cov).max() < 1e-6


def test_merged_gps_replay_tracks_the_window_by_window_replay(short_flight):
    """Integrating up to 20 ms of stored IMU windows per replayed time update changes little."""
    from vehicle_sim.nav.config import NavConfig
    from vehicle_sim.nav.runner import run

    est_exact, est_merged = Estimator(config=NavConfig(gps_replay_window_s=0.0)), Estimator()
    exact = run(short_flight.samples, every_n_imu=25, estimator=est_exact)
    merged = run(short_flight.samples, every_n_imu=25, estimator=est_merged)
    assert est_merged.replayed_windows >= est_exact.replayed_windows > 0
    assert np.abs(merged.pos_ned_m - exact.pos_ned_m).max() < 0.01
    assert np.abs(merged.vel_ned_mps - exact.vel_ned_mps).max() < 0.01
    assert np.abs(merged.cov - exact.cov).max() < 1e-3
    assert not np.array_equal(merged.pos_ned_m, exact.pos_ned_m)  # the merge did happen


def test_an_impact_sample_neither_tilts_the_attitude_nor_vanishes_from_the_covariance(short_flight):
    """A 6 g knock on one IMU sample: propagated on the last ordinary one, its noise inflated."""
    import dataclasses

    plain, knocked = Estimator(), Estimator()
    imus = [i for i, s in enumerate(short_flight.samples) if isinstance(s, ImuSample) and s.t_s > 10.0]
    k = imus[0]
    spike = dataclasses.replace(short_flight.samples[k],
                                accel_mps2=short_flight.samples[k].accel_mps2 + np.array([30.0, 0.0, -50.0]))
    for i, s in enumerate(short_flight.samples[: imus[150]]):
        plain.handle(s)
        knocked.handle(spike if i == k else s)
        if i == k:
            vel_var = (plain.covariance()[3:6, 3:6].trace(), knocked.covariance()[3:6, 3:6].trace())
    att = np.degrees(np.linalg.norm(attitude_error_rad(plain.solution().q_wxyz, knocked.solution().q_wxyz)))
    assert att < 0.05
    assert np.linalg.norm(plain.solution().vel_ned_mps - knocked.solution().vel_ned_mps) < 0.05
    assert vel_var[1] > 2.0 * vel_var[0]  # the unknown impulse is in the covariance
    assert knocked.aid["accel"].reason == "accel: held after an impact"  # 0.6 s later, still held
    assert plain.aid["accel"].reason != knocked.aid["accel"].reason


def test_solution_is_reused_until_the_next_sample_and_is_read_only(short_flight):
    est = Estimator()
    _feed_until(est, short_flight, 8.0)
    first = est.solution()
    assert est.solution() is first
    with pytest.raises(ValueError):
        first.pos_ned_m[0] = 1.0
    nxt = next(s for s in short_flight.samples if isinstance(s, ImuSample) and s.t_s > est.t_s)
    est.handle(nxt)
    second = est.solution()
    assert second is not first and second.t_s == nxt.t_s
    assert not np.array_equal(second.pos_ned_m, first.pos_ned_m)
    assert np.allclose(np.linalg.norm(second.q_wxyz), 1.0, atol=1e-15)
