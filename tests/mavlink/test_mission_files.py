"""The paper's missions in missions/: both formats say the same, and say what the paper flew."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vehicle_sim.autopilot.mission import check_mission
from vehicle_sim.evaluation.mission_file import read_mission_file
from vehicle_sim.geodesy import Home, geodetic_to_ned

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
HOME = Home()  # the default home: 32.06 N, 118.79 E, 20 m AMSL


@pytest.mark.parametrize("name", ["hover", "loop"])
def test_plan_and_waypoints_hold_the_same_valid_items_and_home(name):
    plan = read_mission_file(MISSIONS / f"{name}.plan")
    wpl = read_mission_file(MISSIONS / f"{name}.waypoints")
    assert check_mission(plan.items) is None and check_mission(wpl.items) is None
    assert len(plan.items) == len(wpl.items)
    for a, b in zip(plan.items, wpl.items):
        assert (a.command, a.frame, a.x, a.y) == (b.command, b.frame, b.x, b.y)
        assert a.z == pytest.approx(b.z) and a.param1 == pytest.approx(b.param1)
    for home in (plan.home, wpl.home):
        assert (home.lat_deg, home.lon_deg, home.alt_amsl_m) == (HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m)


def _ned(item) -> tuple[float, float]:
    n, e, _ = geodetic_to_ned(item.x * 1e-7, item.y * 1e-7, HOME.alt_amsl_m, HOME)
    return float(n), float(e)


def test_loop_is_a_30_m_square_at_5_m_flown_at_2_mps_with_3_m_acceptance():
    items = read_mission_file(MISSIONS / "loop.plan").items
    assert [i.command for i in items] == [22, 178, 16, 16, 16, 16]
    assert items[0].z == 5.0 and items[1].param2 == 2.0
    corners = [_ned(i) for i in items[2:]]
    sides = [math.dist(corners[k], corners[(k + 1) % 4]) for k in range(4)]
    assert sides == pytest.approx([30.0] * 4, abs=0.05)
    assert all(i.z == 5.0 and i.param2 == 3.0 and i.frame in (3, 6) for i in items[2:])
    assert math.hypot(*corners[-1]) < 0.05  # the lap ends over home, where it began


def test_hover_takes_off_to_5_m_holds_540_s_and_lands_at_home():
    items = read_mission_file(MISSIONS / "hover.plan").items
    assert [i.command for i in items] == [22, 19, 21]
    assert items[0].z == 5.0 and items[1].z == 5.0 and items[1].param1 == 540.0
    assert all(math.hypot(*_ned(i)) < 0.05 for i in items)
