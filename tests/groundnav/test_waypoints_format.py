"""QGC WPL 110 files: real writers' output, round trips, every malformed-input branch."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from groundnav.formats.errors import FileFormatError
from groundnav.formats.waypoints import (
    format_waypoints,
    parse_waypoints,
    read_waypoints,
    write_waypoints,
)
from groundnav.model.geofence import FenceCircle, GeoFence
from groundnav.model.mission import (
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    find_problems,
    planned_home,
    waypoint,
)

NO_HOME_ROW = MissionItem(command=16, frame=0, current=True, autocontinue=True)

# Mission Planner's writer: CRLF, tabs, 8 decimals on params and lat/lon, 6 on altitude,
# home row 0 in frame 0.
MISSION_PLANNER = (
    "QGC WPL 110\r\n"
    "0\t1\t0\t16\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.36326220\t149.16523790\t584.090000\t1\r\n"
    "1\t0\t3\t22\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.36326220\t149.16523790\t20.000000\t1\r\n"
    "2\t0\t3\t16\t0.00000000\t3.00000000\t0.00000000\t0.00000000\t-35.36272190\t149.16510820\t20.000000\t1\r\n"
    "3\t0\t3\t16\t5.00000000\t3.00000000\t0.00000000\t90.00000000\t-35.36191250\t149.16449450\t25.000000\t1\r\n"
    "4\t0\t3\t177\t2.00000000\t1.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.000000\t1\r\n"
    "5\t0\t3\t20\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.000000\t1\r\n"
)

# pymavlink's mavwp.save(): "%u\t%u\t%u\t%u\t%f\t%f\t%f\t%f\t%f\t%f\t%f\t%u".
PYMAVLINK = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0.000000\t0.000000\t0.000000\t0.000000\t47.397742\t8.545594\t488.000000\t1\n"
    "1\t0\t3\t16\t0.000000\t3.000000\t0.000000\t0.000000\t47.398000\t8.546000\t10.000000\t1\n"
)

# Hand-edited: spaces, a comment, blank lines, trailing whitespace.
HAND_EDITED = """
# survey of the north field
QGC WPL 110
0 1 0 16 0 0 0 0 47.3977419 8.5455938 488.0 1

1  0  3  22  0 0 0 0   0 0 10.0  1
# climb done
2 0 3 16 0 3 0 0 47.3980000 8.5460000 10.0 1   
"""


def test_mission_planner_file_reads_row_0_as_planned_home():
    m = parse_waypoints(MISSION_PLANNER)
    assert m.planned_home == planned_home(-35.3632622, 149.1652379, 584.09)
    assert [i.command for i in m.items] == [22, 16, 16, 177, 20]
    wp3 = m.items[2]
    assert (wp3.param1, wp3.param2, wp3.param4) == (5.0, 3.0, 90.0)
    assert (wp3.lat_deg, wp3.lon_deg, wp3.alt_m) == (-35.3619125, 149.1644945, 25.0)
    assert all(i.frame == MavFrame.GLOBAL_RELATIVE_ALT and i.autocontinue for i in m.items)


def test_do_jump_row_number_becomes_an_item_index():
    m = parse_waypoints(MISSION_PLANNER)
    jump = m.items[3]
    assert jump.command == MavCmd.DO_JUMP
    # Row 2 in the file (home is row 0) is item 1, the first waypoint.
    assert jump.param1 == 1.0 and m.items[1].command == MavCmd.NAV_WAYPOINT
    assert find_problems(m) == []
    assert "\t177\t2\t1\t" in format_waypoints(m)


def test_pymavlink_file_reads():
    m = parse_waypoints(PYMAVLINK)
    assert m.planned_home is not None and m.planned_home.alt_m == 488.0
    assert m.items == (waypoint(47.398, 8.546, 10.0, yaw_deg=0.0),)


def test_any_whitespace_comments_and_blank_lines_are_accepted():
    m = parse_waypoints(HAND_EDITED)
    assert m.planned_home == planned_home(47.3977419, 8.5455938, 488.0)
    assert [i.command for i in m.items] == [22, 16]
    assert m.items[1].lat_deg == 47.398


def test_writing_uses_tabs_lf_no_comments_and_twelve_fields():
    text = format_waypoints(parse_waypoints(HAND_EDITED))
    lines = text.split("\n")
    assert lines[0] == "QGC WPL 110" and lines[-1] == ""
    assert "\r" not in text and "#" not in text
    assert all(" " not in line and len(line.split("\t")) == 12 for line in lines[1:-1])
    assert lines[1] == "0\t1\t0\t16\t0\t0\t0\t0\t47.3977419\t8.5455938\t488\t1"


def test_planned_home_is_written_back_as_row_0_and_items_follow():
    m = Mission(items=(waypoint(47.1, 8.1, 12.5),), planned_home=planned_home(47.0, 8.0, 400.0))
    rows = format_waypoints(m).splitlines()
    assert rows[1].split("\t")[:4] == ["0", "1", "0", "16"]
    assert rows[1].split("\t")[8:11] == ["47", "8", "400"]
    assert rows[2].split("\t") == ["1", "0", "3", "16", "0", "3", "0", "nan", "47.1", "8.1", "12.5", "1"]


def test_mission_without_home_round_trips_through_the_placeholder_row():
    m = Mission(items=(waypoint(47.1, 8.1, 12.5),))
    text = format_waypoints(m)
    assert text.splitlines()[1] == "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1"
    assert parse_waypoints(text) == m


def test_header_only_file_is_an_empty_mission():
    assert parse_waypoints("QGC WPL 110\n") == Mission()


def test_wpl_120_has_no_home_row():
    m = parse_waypoints("QGC WPL 120\n0\t1\t3\t16\t0\t3\t0\t0\t47.1\t8.1\t10\t1\n")
    assert m.planned_home is None
    assert len(m.items) == 1 and m.items[0].current


def test_crlf_and_bom_are_accepted():
    text = "\ufeff" + PYMAVLINK.replace("\n", "\r\n")
    assert parse_waypoints(text) == parse_waypoints(PYMAVLINK)


def test_wpl_round_trip_is_lossless_for_real_files():
    for text in (MISSION_PLANNER, PYMAVLINK, HAND_EDITED):
        m = parse_waypoints(text)
        written = format_waypoints(m)
        assert parse_waypoints(written) == m
        assert format_waypoints(parse_waypoints(written)) == written


_any_float = st.floats(allow_nan=True, allow_infinity=True)
_items = st.builds(
    MissionItem,
    command=st.sampled_from([16, 22, 20, 177, 178, 93, 4000]),
    frame=st.integers(0, 255),
    param1=_any_float,
    param2=_any_float,
    param3=_any_float,
    param4=_any_float,
    lat_deg=_any_float,
    lon_deg=_any_float,
    alt_m=_any_float,
    current=st.booleans(),
    autocontinue=st.booleans(),
)


@settings(max_examples=150, deadline=None)
@given(items=st.lists(_items, max_size=8), home=st.none() | _items)
def test_wpl_round_trip_is_lossless_for_any_values(items, home):
    assume(home != NO_HOME_ROW)  # that exact row means "no planned home"
    m = Mission(items=tuple(items), planned_home=home)
    assert parse_waypoints(format_waypoints(m)) == m


def test_write_then_read_file(tmp_path):
    m = parse_waypoints(MISSION_PLANNER)
    path = tmp_path / "field.waypoints"
    write_waypoints(m, path)
    assert read_waypoints(path) == m
    assert path.read_bytes().startswith(b"QGC WPL 110\n0\t1\t0\t16\t")


def test_writing_a_mission_with_a_fence_is_refused(tmp_path):
    m = Mission(items=(waypoint(47.0, 8.0, 10.0),), fence=GeoFence(circles=(FenceCircle(True, 47.0, 8.0, 10.0),)))
    with pytest.raises(ValueError, match="save it as .plan"):
        write_waypoints(m, tmp_path / "x.waypoints")
    assert not (tmp_path / "x.waypoints").exists()


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("", 1, "empty file: expected a 'QGC WPL 110' or 'QGC WPL 120' header"),
        ("# just a comment\n\n", 1, "empty file"),
        ("QGC WPL 100\n0 1 0 16 0 0 0 0 0 0 0 1\n", 1, "expected header 'QGC WPL 110' or 'QGC WPL 120'"),
        ("\n\nwaypoints\n", 3, "expected header"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3\n", 2, "expected 12 fields, found 11"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 1 9\n", 2, "expected 12 fields, found 13"),
        ("QGC WPL 110\nx 1 0 16 0 0 0 0 1 2 3 1\n", 2, "field 1 (index)"),
        ("QGC WPL 110\n0 yes 0 16 0 0 0 0 1 2 3 1\n", 2, "field 2 (current)"),
        ("QGC WPL 110\n0 1 0.5 16 0 0 0 0 1 2 3 1\n", 2, "field 3 (frame)"),
        ("QGC WPL 110\n0 1 0 WAYPOINT 0 0 0 0 1 2 3 1\n", 2, "field 4 (command)"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 true\n", 2, "field 12 (autocontinue)"),
        ("QGC WPL 110\n0 1 0 16 zero 0 0 0 1 2 3 1\n", 2, "field 5 (param1)"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 47,1 2 3 1\n", 2, "field 9 (lat/x)"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3m 1\n", 2, "field 11 (alt/z)"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 1\n# c\n2 0 3 16 0 3 0 0 1 2 3 1\n", 4, "index 2 out of order, expected 1"),
        ("QGC WPL 110\n1 1 0 16 0 0 0 0 1 2 3 1\n", 2, "index 1 out of order, expected 0"),
        ("QGC WPL 110\n0 2 0 16 0 0 0 0 1 2 3 1\n", 2, "must be 0 or 1"),
        ("QGC WPL 110\n0 1 0 16 0 0 0 0 1 2 3 5\n", 2, "must be 0 or 1"),
        ("QGC WPL 110\n0 1 300 16 0 0 0 0 1 2 3 1\n", 2, "frame must be 0..255"),
        ("QGC WPL 110\n0 1 0 70000 0 0 0 0 1 2 3 1\n", 2, "command 0..65535"),
    ],
)
def test_malformed_file_names_the_line(text, line, fragment):
    with pytest.raises(FileFormatError) as info:
        parse_waypoints(text, source="bad.waypoints")
    err = info.value
    assert err.line == line
    assert fragment in err.reason
    assert str(err).startswith(f"bad.waypoints:{line}: ")


def test_non_utf8_file_is_a_format_error(tmp_path):
    path = tmp_path / "latin1.waypoints"
    path.write_bytes(b"QGC WPL 110\n# caf\xe9\n")
    with pytest.raises(FileFormatError, match="not UTF-8"):
        read_waypoints(path)


def test_nan_and_large_values_survive_as_text():
    item = MissionItem(command=4000, frame=2, param1=math.nan, param2=1e20, param3=-0.5, param4=1e-9)
    text = format_waypoints(Mission(items=(item,)))
    assert "\tnan\t1e+20\t-0.5\t1e-09\t" in text
    assert parse_waypoints(text).items == (item,)


@pytest.mark.parametrize("name", ["loop.waypoints", "hover.waypoints"])
def test_the_shipped_files_read_as_pymavlinks_mavwp_reads_them(name):
    """mavwp is the cross-check, not the reader: it has no line numbers or field names in its errors."""
    from pymavlink import mavwp

    path = Path(__file__).resolve().parents[2] / "missions" / name
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    theirs = [loader.wp(i) for i in range(loader.count())]
    mission = read_waypoints(path)
    assert mission.planned_home is not None and len(theirs) == len(mission.items) + 1  # row 0 is home
    for ours, wp in zip(mission.items, theirs[1:]):
        assert (ours.command, ours.frame, ours.autocontinue) == (wp.command, wp.frame, bool(wp.autocontinue))
        assert ours.params == pytest.approx((wp.param1, wp.param2, wp.param3, wp.param4, wp.x, wp.y, wp.z),
                                            nan_ok=True)
