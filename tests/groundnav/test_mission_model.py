"""Mission model: validation names the item and field of each problem."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from groundnav.model.mission import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    MissionLimits,
    MissionValidationError,
    find_problems,
    planned_home,
    validate_mission,
    waypoint,
)

HOME = planned_home(47.3977419, 8.5455938, 488.0)


def _mission(*items: MissionItem) -> Mission:
    return Mission(items=tuple(items), planned_home=HOME)


def _located(problems: list[MissionValidationError]) -> list[tuple[int | None, str]]:
    return [(p.item_index, p.field) for p in problems]


def test_new_waypoint_has_the_3_m_default_acceptance_radius():
    wp = waypoint(47.0, 8.0, 10.0)
    assert wp.param2 == DEFAULT_ACCEPTANCE_RADIUS_M == 3.0
    assert wp.frame == MavFrame.GLOBAL_RELATIVE_ALT
    assert math.isnan(wp.param4)


def test_valid_mission_has_no_problems_and_validates_to_itself():
    m = _mission(
        MissionItem(command=MavCmd.NAV_TAKEOFF, alt_m=10.0, lat_deg=47.0, lon_deg=8.0),
        waypoint(47.001, 8.001, 10.0),
        MissionItem(command=MavCmd.DO_JUMP, frame=MavFrame.MISSION, param1=1, param2=2),
        MissionItem(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION),
    )
    assert find_problems(m) == []
    assert validate_mission(m) is m


@pytest.mark.parametrize(
    ("item", "field"),
    [
        (waypoint(90.5, 8.0, 10.0), "lat_deg"),
        (waypoint(-91.0, 8.0, 10.0), "lat_deg"),
        (waypoint(math.nan, 8.0, 10.0), "lat_deg"),
        (waypoint(47.0, 180.01, 10.0), "lon_deg"),
        (waypoint(47.0, -200.0, 10.0), "lon_deg"),
        (waypoint(47.0, 8.0, 10001.0), "alt_m"),
        (waypoint(47.0, 8.0, -600.0), "alt_m"),
        (waypoint(47.0, 8.0, math.inf), "alt_m"),
        (waypoint(47.0, 8.0, 10.0, acceptance_radius_m=-1.0), "param2"),
        (waypoint(47.0, 8.0, 10.0, acceptance_radius_m=math.nan), "param2"),
        (waypoint(47.0, 8.0, 10.0, hold_s=math.inf), "param1"),
        (replace(waypoint(47.0, 8.0, 10.0), param3=-math.inf), "param3"),
        (replace(waypoint(47.0, 8.0, 10.0), frame=42), "frame"),
        (replace(waypoint(47.0, 8.0, 10.0), frame=MavFrame.MISSION), "frame"),
        (replace(waypoint(47.0, 8.0, 10.0), command=70000), "command"),
        (MissionItem(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, lat_deg=math.inf), "lat_deg"),
    ],
)
def test_problem_names_the_item_and_field(item, field):
    m = _mission(waypoint(47.0, 8.0, 10.0), item)
    problems = find_problems(m)
    assert (1, field) in _located(problems)
    assert all(p.item_index == 1 for p in problems)
    assert str(problems[0]).startswith(f"item 1, {problems[0].field}: ")


def test_nan_yaw_is_allowed_because_mavlink_uses_it_for_unset():
    assert find_problems(_mission(waypoint(47.0, 8.0, 10.0, yaw_deg=math.nan))) == []


def test_non_global_items_do_not_get_lat_lon_ranges():
    speed = MissionItem(
        command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1, param2=5, param3=-1,
        lat_deg=500.0, lon_deg=-500.0, alt_m=math.nan,
    )
    assert find_problems(_mission(speed)) == []


@pytest.mark.parametrize(
    ("jump", "field"),
    [
        (MissionItem(command=MavCmd.DO_JUMP, frame=2, param1=5, param2=1), "param1"),
        (MissionItem(command=MavCmd.DO_JUMP, frame=2, param1=0.5, param2=1), "param1"),
        (MissionItem(command=MavCmd.DO_JUMP, frame=2, param1=1, param2=1), "param1"),  # itself
        (MissionItem(command=MavCmd.DO_JUMP, frame=2, param1=0, param2=-2), "param2"),
        (MissionItem(command=MavCmd.DO_JUMP, frame=2, param1=0, param2=1.5), "param2"),
    ],
)
def test_do_jump_target_and_repeat_count_are_checked(jump, field):
    problems = find_problems(_mission(waypoint(47.0, 8.0, 10.0), jump))
    assert _located(problems) == [(1, field)]


def test_altitude_limits_are_configurable():
    m = _mission(waypoint(47.0, 8.0, 150.0))
    assert find_problems(m) == []
    limited = find_problems(m, MissionLimits(alt_min_m=0.0, alt_max_m=120.0))
    assert _located(limited) == [(0, "alt_m")]
    assert "0..120 m" in limited[0].reason


def test_planned_home_problems_are_mission_level():
    m = Mission(items=(waypoint(47.0, 8.0, 10.0),), planned_home=planned_home(95.0, 8.0, 400.0))
    problems = find_problems(m)
    assert _located(problems) == [(None, "planned_home")]
    assert "lat_deg" in problems[0].reason


def test_zero_acceptance_radius_means_the_vehicle_default_as_qgc_writes_it():
    assert find_problems(_mission(waypoint(47.0, 8.0, 10.0, acceptance_radius_m=0.0))) == []


def test_planned_home_needs_no_acceptance_radius():
    assert HOME.param2 == 0.0
    assert find_problems(_mission(waypoint(47.0, 8.0, 10.0))) == []


def test_too_many_items_is_reported():
    m = _mission(*[waypoint(47.0, 8.0, 10.0)] * 4)
    assert _located(find_problems(m, MissionLimits(max_items=3))) == [(None, "items")]


def test_validate_raises_the_first_problem_and_lists_all():
    m = _mission(waypoint(91.0, 8.0, 10.0), waypoint(47.0, 8.0, 10.0, acceptance_radius_m=-1.0))
    with pytest.raises(MissionValidationError) as info:
        validate_mission(m)
    err = info.value
    assert (err.item_index, err.field) == (0, "lat_deg")
    assert _located(list(err.problems)) == [(0, "lat_deg"), (1, "param2")]


def test_items_with_unset_params_compare_equal_and_hash_alike():
    a = waypoint(47.0, 8.0, 10.0)
    b = waypoint(47.0, 8.0, 10.0)
    assert a is not b and a == b and hash(a) == hash(b)
    assert a != replace(a, param4=0.0)
    assert a != replace(a, current=True)
    assert len({a, b}) == 1


def test_item_from_params_is_the_inverse_of_params():
    item = MissionItem(MavCmd.NAV_LOITER_TIME, MavFrame.GLOBAL, 5.0, 0.0, 2.0, math.nan, 47.1, 8.2, 30.0,
                       current=True, autocontinue=False)
    again = MissionItem.from_params(item.command, item.frame, item.params, current=True, autocontinue=False)
    assert again == item and again.params[6] == 30.0
    with pytest.raises(ValueError, match="expected 7 params, got 6"):
        MissionItem.from_params(MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL, item.params[:6])
