"""The truth-fed scripted flyer: takes off, follows its plan, lands."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.scenario import load_scenario
from vehicle_sim.world.scripted import FlightPlan, Setpoint, Trajectory, fly_scripted
from vehicle_sim.world.world import World


def test_square_flight_tracks_the_plan_and_lands_at_the_start():
    world = World(seed=1)
    plan = FlightPlan.square(side_m=4.0, alt_m=5.0, hold_s=0.5)
    run = fly_scripted(world, plan, 60.0)
    assert run.phases[-1] == "landed"
    assert world.truth.on_ground
    assert np.hypot(*world.truth.pos_ned_m[:2]) < 0.2
    traj = Trajectory(plan, np.zeros(3))
    errors = [np.linalg.norm(traj.at(t.t_s).pos_ned_m - t.pos_ned_m) for t in run.truth if not t.on_ground]
    assert max(errors) < 0.75  # peak 3.75 m/s, 5.8 m/s^2 legs: lag of the attitude loop
    heights = [t.height_agl_m for t in run.truth]
    assert max(heights) == pytest.approx(5.0 + world.airframe.cg_height_m, abs=0.3)
    assert set(run.phases) >= {"spool_up", "takeoff", "mission", "land", "landed"}


def test_hover_in_still_air_stays_within_a_centimetre_of_the_setpoint():
    world = World(seed=2)
    run = fly_scripted(world, FlightPlan.hover(alt_m=5.0, hold_s=10.0), 14.0)
    hovering = [t for t, p in zip(run.truth, run.phases) if p == "mission" and t.t_s > 9.0]
    assert hovering
    assert max(np.linalg.norm(t.pos_ned_m - [0.0, 0.0, -5.0]) for t in hovering) < 0.01


def test_yaw_setpoints_are_followed_in_a_gusty_breeze():
    world = World(seed=3, scenario=load_scenario("loop_gust"))
    plan = FlightPlan(setpoints=(Setpoint((3.0, 0.0, -4.0), yaw_deg=90.0, hold_s=3.0),), takeoff_alt_m=4.0)
    run = fly_scripted(world, plan, 15.0)
    last = [t for t, p in zip(run.truth, run.phases) if p == "mission"][-1]
    q = last.q_wxyz
    yaw = np.degrees(np.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2)))
    assert yaw == pytest.approx(90.0, abs=3.0)
    assert np.linalg.norm(last.pos_ned_m - [3.0, 0.0, -4.0]) < 0.5
