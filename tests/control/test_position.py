import math

import numpy as np
import pytest

from vehicle_sim.control.attitude import quat_dcm_z
from vehicle_sim.control.gains import ControlGains
from vehicle_sim.control.position import N_POS_OUT, N_POS_STATE, body_z_to_quat, position_step
from vehicle_sim.control.vehicle import GRAVITY_MPS2, VehicleModel

VEH = VehicleModel()


def _run(p_sp, pos, vel=(0, 0, 0), n=1, gains=None, state=None, xy=True, z=True):
    gains = gains or ControlGains()
    state = np.zeros(N_POS_STATE) if state is None else state
    out = np.zeros(N_POS_OUT)
    for _ in range(n):
        position_step(
            np.array(p_sp, float), np.zeros(3), np.zeros(3), 0.0, xy, z, np.array(pos, float),
            np.array(vel, float), True, state, gains.as_array(), VEH.as_array(), 0.02, out,
        )
    return out, state


def test_on_setpoint_the_thrust_is_the_weight_and_level():
    out, _ = _run((0, 0, -5), (0, 0, -5))
    assert out[2] == pytest.approx(-VEH.mass_kg * GRAVITY_MPS2)
    assert out[3:7] == pytest.approx([1, 0, 0, 0])


def test_far_setpoint_is_speed_and_tilt_limited():
    out, _ = _run((100, 0, -5), (0, 0, -5))
    g = ControlGains()
    assert math.hypot(out[7], out[8]) == pytest.approx(g.vel_max_xy_mps)
    tilt = math.atan2(math.hypot(out[0], out[1]), -out[2])
    assert tilt <= g.tilt_max_rad + 1e-9
    assert out[0] > 0  # accelerate north: thrust tilted north


def test_climb_rate_demand_is_limited_both_ways():
    up, _ = _run((0, 0, -50), (0, 0, 0))
    down, _ = _run((0, 0, 50), (0, 0, 0))
    g = ControlGains()
    assert up[9] == pytest.approx(-g.vel_max_up_mps)
    assert down[9] == pytest.approx(g.vel_max_down_mps)


def test_velocity_integrator_stops_at_the_tilt_limit():
    # The vehicle is stuck (zero velocity) far from its setpoint for a long time: the
    # integrator may only grow until the demand reaches the tilt limit, then freezes.
    g = ControlGains()
    _, state = _run((100, 0, -5), (0, 0, -5), n=2000)
    frozen = state[3]
    _, state = _run((100, 0, -5), (0, 0, -5), n=2000, state=state)
    assert state[3] == frozen
    demand = g.vel_p_xy * g.vel_max_xy_mps + g.vel_i_xy * frozen
    assert demand == pytest.approx(GRAVITY_MPS2 * math.tan(g.tilt_max_rad), abs=0.05)


def test_position_integrator_freezes_while_speed_limited():
    _, state = _run((100, 0, -5), (0, 0, -5), n=500)
    assert state[0] == 0.0


def test_velocity_integrator_is_clamped_when_unsaturated():
    # Small steady velocity error (as from a steady wind): integrator grows to its clamp.
    gains = ControlGains()
    _, state = _run((0, 0, -5), (0, 0, -5), vel=(-0.5, 0, 0), n=1500, xy=False)
    assert gains.vel_i_xy * state[3] == pytest.approx(gains.vel_i_limit_xy_mps2)


def test_body_z_to_quat_keeps_axis_and_heading():
    out = np.zeros(4)
    z = np.array([0.2, -0.1, 0.97])
    z /= np.linalg.norm(z)
    body_z_to_quat(z[0], z[1], z[2], 1.0, out, 0)
    assert np.allclose(quat_dcm_z(*out), z)
    w, x, y, zz = out
    heading = math.atan2(2 * (w * zz + x * y), 1 - 2 * (y * y + zz * zz))
    assert heading == pytest.approx(1.0, abs=0.05)


def test_non_finite_position_gives_level_hover_thrust():
    out, state = _run((0, 0, -5), (np.nan, 0, -5))
    assert np.all(np.isfinite(out))
    assert out[2] == pytest.approx(-VEH.mass_kg * GRAVITY_MPS2)
    assert np.all(state == 0.0)
