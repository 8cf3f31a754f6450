import math
from pathlib import Path

import pytest

from vehicle_sim.autopilot.mission import MavCmd, check_mission
from vehicle_sim.evaluation.mission_file import MissionFileError, parse_plan, parse_waypoints, read_mission_file

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.mark.parametrize("name", ["loop.plan", "loop.waypoints", "hover.plan", "hover.waypoints"])
def test_repository_missions_read_into_flyable_items(name):
    mf = read_mission_file(MISSIONS / name)
    assert check_mission(mf.items) is None
    assert mf.home is not None and mf.home.lat_deg == pytest.approx(32.06)
    assert [it.seq for it in mf.items] == list(range(len(mf.items)))
    assert mf.items[0].command == MavCmd.NAV_TAKEOFF


def test_plan_and_waypoints_of_the_loop_agree():
    a = read_mission_file(MISSIONS / "loop.plan").items
    b = read_mission_file(MISSIONS / "loop.waypoints").items
    assert [(i.command, i.frame, i.x, i.y, i.z, i.param2) for i in a] == [
        (i.command, i.frame, i.x, i.y, i.z, i.param2) for i in b
    ]


def test_waypoints_home_row_is_not_an_item_and_nan_yaw_survives():
    text = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t10.0\t20.0\t5.0\t1\n1\t0\t3\t16\t0\t3\t0\tnan\t10.001\t20.0\t5.0\t1\n"
    mf = parse_waypoints(text)
    assert mf.home.lat_deg == 10.0
    assert len(mf.items) == 1
    item = mf.items[0]
    assert (item.seq, item.x, item.param2) == (0, 100010000, 3.0)
    assert math.isnan(item.param4)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("hello", "not a QGC WPL 110"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\n", "line 2: expected 12 columns"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tx\t20\t5\t1\n", "non-numeric"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95\t20\t5\t1\n", "bad home position"),
    ],
)
def test_bad_waypoints_name_what_is_wrong(text, message):
    with pytest.raises(MissionFileError, match=message):
        parse_waypoints(text, "f.waypoints")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not JSON"),
        ('{"fileType": "Other"}', "not a .plan"),
        ('{"fileType": "Plan", "mission": {}}', "missing mission.items"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}', r"items\[0\]: item type"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "params": [1]}]}}', "list of 7"),
    ],
)
def test_bad_plans_name_what_is_wrong(text, message):
    with pytest.raises(MissionFileError, match=message):
        parse_plan(text, "f.plan")


def test_unknown_suffix_is_refused():
    with pytest.raises(MissionFileError, match="unknown mission file type"):
        read_mission_file(MISSIONS / "notes.txt")


def test_missing_file_is_named():
    with pytest.raises(MissionFileError, match="cannot read"):
        read_mission_file(MISSIONS / "no_such_mission.plan")
