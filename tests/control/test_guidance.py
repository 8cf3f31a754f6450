import numpy as np
import pytest

from vehicle_sim.control.guidance import Goal, GoalKind, Guidance


def _fly(goal, start=(0, 0, -5), steps=2000, dt=0.02, follow=True):
    g = Guidance()
    g.reset(np.array(start, float), 0.0)
    pos = np.array(start, float)
    speeds = []
    for _ in range(steps):
        g.update(goal, pos, dt, 2.0, 1.0, 3.0)
        if follow:
            pos = g.p_sp_ned_m.copy()
        speeds.append(np.linalg.norm(g.v_ff_ned_mps[:2]))
    return g, np.array(speeds)


def test_setpoint_reaches_the_target_and_stops_there():
    g, speeds = _fly(Goal(GoalKind.FLY, target_ned_m=(30.0, 0.0, -5.0), speed_xy_mps=2.0))
    assert g.p_sp_ned_m == pytest.approx([30, 0, -5])
    assert speeds.max() == pytest.approx(2.0)
    assert speeds[-1] == 0.0


def test_setpoint_accelerates_within_the_limit():
    _, speeds = _fly(Goal(GoalKind.FLY, target_ned_m=(30.0, 0.0, -5.0), speed_xy_mps=2.0))
    assert np.max(np.diff(speeds)) <= 2.0 * 0.02 + 1e-9


def test_setpoint_stays_within_lookahead_of_a_stuck_vehicle():
    g, _ = _fly(Goal(GoalKind.FLY, target_ned_m=(30.0, 0.0, -5.0)), follow=False)
    assert g.p_sp_ned_m[0] == pytest.approx(3.0)


def test_climb_uses_the_vertical_speed_limit():
    goal = Goal(GoalKind.FLY, target_ned_m=(0.0, 0.0, -10.0), speed_up_mps=1.0)
    g = Guidance()
    g.reset(np.zeros(3), 0.0)
    for _ in range(200):
        g.update(goal, g.p_sp_ned_m.copy(), 0.02, 2.0, 1.0, 3.0)
    assert g.v_ff_ned_mps[2] == pytest.approx(-1.0)


def test_land_descends_at_the_landing_speed_in_velocity_mode():
    goal = Goal(GoalKind.LAND, target_ned_m=(1.0, 2.0, 0.0), speed_down_mps=0.5)
    g = Guidance()
    g.reset(np.array([0.0, 0.0, -5.0]), 0.0)
    for _ in range(100):
        g.update(goal, np.array([0.0, 0.0, -5.0]), 0.02, 2.0, 1.0, 3.0)
    assert not g.z_pos_mode
    assert g.v_ff_ned_mps[2] == pytest.approx(0.5)
    assert g.p_sp_ned_m[:2] == pytest.approx([1.0, 2.0])


def test_without_horizontal_position_guidance_flies_zero_horizontal_velocity():
    goal = Goal(GoalKind.FLY, target_ned_m=(30.0, 0.0, -5.0), xy_position_valid=False)
    g, speeds = _fly(goal, steps=100, follow=False)
    assert not g.xy_pos_mode
    assert speeds.max() == 0.0
