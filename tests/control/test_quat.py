import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vehicle_sim.quat import qmul_wxyz, quat_from_euler, quat_to_euler


def test_euler_round_trip():
    r, p, y = quat_to_euler(quat_from_euler(0.2, -0.3, 2.5))
    assert (r, p, y) == pytest.approx((0.2, -0.3, 2.5))


@pytest.mark.parametrize("roll, pitch, yaw", [(0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-1.2, 0.7, -2.9)])
def test_quat_from_euler_matches_scipy_zyx_body_to_ned(roll, pitch, yaw):
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    q = quat_from_euler(roll, pitch, yaw)
    assert q == pytest.approx(np.sign(q[0] * w) * np.array([w, x, y, z]), abs=1e-12)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)


def test_quat_to_euler_clamps_pitch_at_gimbal_lock():
    r, p, y = quat_to_euler(1.0000001 * quat_from_euler(0.0, np.pi / 2, 0.0))
    assert p == pytest.approx(np.pi / 2) and np.isfinite(r) and np.isfinite(y)


def test_qmul_wxyz_composes_rotations_like_scipy():
    a, b = quat_from_euler(0.3, -0.2, 1.0), quat_from_euler(-1.2, 0.7, -2.9)
    x, y, z, w = (Rotation.from_quat(np.roll(a, -1)) * Rotation.from_quat(np.roll(b, -1))).as_quat()
    q = np.array(qmul_wxyz(*a, *b))
    assert q == pytest.approx(np.sign(q[0] * w) * np.array([w, x, y, z]), abs=1e-12)
