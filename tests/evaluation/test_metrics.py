import numpy as np
import pytest

from vehicle_sim.evaluation import metrics


def test_hover_stats_of_a_known_offset_and_circle():
    t = np.linspace(0, 2 * np.pi, 4001)[:-1]
    pos = np.column_stack([0.3 * np.cos(t), 0.3 * np.sin(t), np.full_like(t, -5.1)])
    vel = np.column_stack([-0.3 * np.sin(t), 0.3 * np.cos(t), np.zeros_like(t)])
    s = metrics.hover_stats(pos, vel, np.array([0.0, 0.0, -5.0]))
    assert s.north_1sigma_m == pytest.approx(0.3 / np.sqrt(2), rel=1e-6)
    assert s.east_1sigma_m == pytest.approx(0.3 / np.sqrt(2), rel=1e-6)
    assert s.down_1sigma_m == pytest.approx(0.1, rel=1e-9)
    assert s.max_horizontal_m == pytest.approx(0.3, rel=1e-9)
    assert s.max_speed_mps == pytest.approx(0.3, rel=1e-9)


def test_rmse_of_a_known_error():
    err = np.array([[3.0, 0.0], [-3.0, 1.0], [3.0, -1.0], [-3.0, 1.0]])
    assert metrics.rmse(err) == pytest.approx([3.0, np.sqrt(0.75)])


def test_attitude_error_of_a_pure_yaw_offset_wraps():
    yaw_true = np.radians([179.0, -179.0])
    yaw_est = np.radians([-179.0, 179.0])

    def q_yaw(y):
        return np.column_stack([np.cos(y / 2), 0 * y, 0 * y, np.sin(y / 2)])

    e, angle = metrics.attitude_error_deg(q_yaw(yaw_est), q_yaw(yaw_true))
    assert e[:, 2] == pytest.approx([2.0, -2.0])
    assert e[:, :2] == pytest.approx(np.zeros((2, 2)), abs=1e-9)
    assert angle == pytest.approx([2.0, 2.0])


def test_nees_of_a_scaled_error_is_known():
    P = np.tile(np.diag([4.0, 1.0]), (3, 1, 1))
    err = np.array([[2.0, 0.0], [0.0, 1.0], [2.0, 1.0]])
    assert metrics.nees(err, P) == pytest.approx([1.0, 1.0, 2.0])


def test_offset_track_gives_its_offset_as_deviation():
    route = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]])
    along = np.linspace(0.0, 30.0, 50)
    track = np.column_stack([along, np.full_like(along, -0.87)])
    d = metrics.distance_to_polyline(track, route)
    assert d == pytest.approx(np.full(50, 0.87))
    # Beyond the corner the nearest point is the next segment.
    assert metrics.distance_to_polyline(np.array([[31.0, 10.0]]), route) == pytest.approx([1.0])


def test_closest_approach_per_waypoint():
    track = np.array([[0.0, 0.0], [10.0, 1.0], [20.0, 0.0]])
    wps = np.array([[10.0, 0.0], [20.0, 3.0]])
    assert metrics.closest_approach_m(track, wps) == pytest.approx([1.0, 3.0])


def test_outage_drift_is_growth_from_outage_start():
    t = np.arange(0.0, 100.0, 1.0)
    err = np.where(t < 20, 0.5, 0.5 + 0.02 * (t - 20))
    assert metrics.outage_drift_m(t, err, 20.0, 80.0) == pytest.approx(1.2)
    with pytest.raises(ValueError, match="no samples"):
        metrics.outage_drift_m(t, err, 200.0, 300.0)


def _q_axis_angle(axis, angle_rad):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle_rad / 2)], np.sin(angle_rad / 2) * axis])


def test_attitude_rotvec_is_the_body_frame_rotation_from_estimate_to_truth():
    q_est = _q_axis_angle([0, 0, 1], np.radians(90.0))
    dtheta = np.array([0.02, -0.01, 0.03])
    q_d = _q_axis_angle(dtheta, np.linalg.norm(dtheta))
    q_true = metrics.quat_multiply_wxyz(q_est[None], q_d[None])
    assert metrics.attitude_error_rotvec(q_est[None], q_true) == pytest.approx(dtheta[None], abs=1e-12)
    # The sign of a quaternion does not matter; a zero error stays zero.
    assert metrics.attitude_error_rotvec(q_est[None], -q_true) == pytest.approx(dtheta[None], abs=1e-12)
    assert metrics.attitude_error_rotvec(q_est[None], q_est[None]) == pytest.approx(np.zeros((1, 3)))


def test_hold_mask_waits_for_the_setpoint_to_settle_and_needs_the_air():
    t = np.arange(0.0, 20.0, 0.5)
    sp = np.zeros((len(t), 3))
    sp[t < 4.0, 2] = -t[t < 4.0]  # climbing setpoint until 4 s
    sp[t >= 4.0, 2] = -4.0
    in_air = t >= 1.0
    in_air[t >= 18.0] = False
    mask = metrics.hold_mask(t, sp, in_air, settle_s=5.0)
    assert not mask[t < 9.0].any()
    assert mask[(t >= 9.0) & (t < 18.0)].all()
    assert not mask[t >= 18.0].any()
