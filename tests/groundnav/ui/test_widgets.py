"""The widgets' pure renderers: colours, thresholds, geometry."""

import math

import pytest

from groundnav.ui.braille import Canvas
from groundnav.ui.views import AttitudeView, LogLine, MapView, RatioView, StatusView
from groundnav.ui.widgets.attitude import horizon_text
from groundnav.ui.widgets.health_bars import ratio_bar
from groundnav.ui.widgets.local_map import map_text
from groundnav.ui.widgets.messages_log import log_line_text
from groundnav.ui.widgets.status_line import format_flight_time, status_text


def test_ratio_bar_shows_the_value_and_the_grade_it_was_given():
    bar = ratio_bar(RatioView("gps_p_tr", 1.8, grade="red"), 20, 8)
    assert "1.80" in bar.plain and bar.plain.endswith("red")
    assert any("red" in str(span.style) for span in bar.spans)
    # the widget does not grade: a config with other thresholds decides (0.9 is red at ratio_red 0.8)
    strict = ratio_bar(RatioView("gps_p_tr", 0.9, grade="red"), 20, 8)
    assert strict.plain.endswith("red")
    assert ratio_bar(RatioView("gps_p_tr", math.nan), 20, 8).plain.endswith("unknown")


def test_message_colours_follow_severity():
    assert "red" in str(log_line_text(LogLine(1.0, 2, "Failsafe: RTL")).spans[1].style)
    assert "yellow" in str(log_line_text(LogLine(1.0, 4, "GPS glitch")).spans[1].style)
    assert log_line_text(LogLine(1.0, 6, "Takeoff")).plain.split()[1] == "INFO"


def test_status_line_names_link_mode_armed_gps_battery_waypoint_time():
    text = status_text(StatusView(link_state="ok", mode="MISSION", armed=True, gps_fix_type=3, satellites=12,
                                  battery_v=15.2, battery_pct=55, estimator_grade="green", wp_current=2, wp_total=6,
                                  wp_dist_m=8.4, flight_time_s=125)).plain
    for part in ("LINK 0% loss", "MISSION", "ARMED", "GPS 3D 12 sats", "15.2V 55%", "EST green", "WP 2/6 8m", "2:05"):
        assert part in text
    assert format_flight_time(3725) == "1:02:05"


def test_horizon_tilts_up_on_the_right_when_rolling_right():
    text = horizon_text(AttitudeView(roll_rad=math.radians(20)), 21, 9).plain.splitlines()

    def horizon_row(col: int) -> int:
        return next(r for r, line in enumerate(text) if line[col] in "_/\\")

    assert horizon_row(20) < horizon_row(0)


def test_horizon_drops_when_pitching_up():
    level = horizon_text(AttitudeView(), 21, 9).plain.splitlines()
    up = horizon_text(AttitudeView(pitch_rad=math.radians(15)), 21, 9).plain.splitlines()
    assert next(r for r, l in enumerate(up) if "_" in l) > next(r for r, l in enumerate(level) if "_" in l)


def test_map_draws_home_vehicle_waypoints_and_their_circles():
    view = MapView(vehicle_ne_m=(10.0, 10.0), waypoints_ne_m=((30.0, 0.0), (30.0, 30.0)), acceptance_radius_m=(3.0, 3.0))
    text = map_text(view, 60, 20).plain
    assert "H" in text and "^" in text and "1" in text and "2" in text
    # a circle around waypoint 1 puts dots on both sides of its label
    row = next(line for line in text.splitlines() if "1" in line)
    col = row.index("1")
    assert any(ch != " " for ch in row[max(0, col - 4):col]) and any(ch != " " for ch in row[col + 1:col + 5])


def test_map_copes_with_nan_and_nothing_to_show():
    assert "H" in map_text(MapView(vehicle_ne_m=(math.nan, 1.0), track_ne_m=((math.nan, 0.0),)), 30, 10).plain
    # a position without a heading (GLOBAL_POSITION_INT before any ATTITUDE) is a dot, not a crash
    rows = map_text(MapView(vehicle_ne_m=(5.0, 5.0), heading_rad=math.nan), 30, 10).plain.splitlines()
    assert "o" in "".join(row for row in rows if "vehicle" not in row)  # the legend names the arrow


def test_braille_dots_combine_within_a_cell():
    c = Canvas(1, 1)
    c.set_dot(0, 0)
    c.set_dot(1, 3)
    assert c.plain_lines() == [chr(0x2800 + 0x01 + 0x80)]
    c.set_dot(5, 5)  # outside: ignored
    assert c.plain_lines() == [chr(0x2881)]


def test_status_line_shortens_its_labels_to_fit_80_columns_and_adds_the_mission_note_only_if_room():
    v = StatusView(link_state="ok", link_loss_pct=1.2, mode="MISSION", armed=True, gps_fix_type=3, satellites=14,
                   battery_v=15.9, battery_pct=71, estimator_grade="amber", wp_current=3, wp_total=6, wp_dist_m=14.6,
                   flight_time_s=83)
    wide = status_text(v, 130, "not uploaded").plain
    assert "GPS 3D 14 sats" in wide and "| UNSIGNED |" in wide and wide.endswith("● not uploaded")
    narrow = status_text(v, 78, "not uploaded").plain
    assert len(narrow) <= 78 and "●" not in narrow
    for part in ("LINK 1%", "MISSION", "ARMED", "GPS 3D(14)", "15.9V 71%", "EST amber", "WP 3/6 15m", "1:23"):
        assert part in narrow
    assert "BAT -" in status_text(StatusView(), 78).plain  # an unknown battery keeps its label


def test_key_hints_wrap_between_hints_never_inside_one():
    from groundnav.ui.widgets.key_hints import GAP, pack_hints

    hints = [("a", "Arm"), ("t", "Takeoff"), ("m", "Start mission"), ("ctrl+x", "A very long description indeed")]
    rows = pack_hints(hints, 20)
    assert [h for row in rows for h in row] == hints
    assert rows[0] == [("a", "Arm"), ("t", "Takeoff")]  # 5 + GAP + 9 = 16 cells; the next would not fit
    assert all(len(row) == 1 or sum(len(k) + 1 + len(d) for k, d in row) + GAP * (len(row) - 1) <= 20 for row in rows)
    assert pack_hints(hints, 0) == [hints]


def test_map_draws_the_fence_in_its_colours_and_rally_points_and_fits_them_in():
    view = MapView(
        waypoints_ne_m=((10.0, 0.0),),
        fence_polygons_ne_m=((True, ((-100.0, -100.0), (-100.0, 100.0), (100.0, 100.0), (100.0, -100.0))),),
        fence_circles_ne_m=((False, 50.0, 50.0, 10.0),),
        rally_ne_m=((-60.0, 0.0),),
    )
    text = map_text(view, 60, 20)
    lines = text.plain.splitlines()
    colours = {str(span.style) for span in text.spans}
    assert "green" in colours and "red" in colours
    assert any("R" in line for line in lines[:-1]) and "R rally" in lines[-1]
    # the 200 m square sets the scale: the map grew to hold it
    assert "1 cell = " in lines[-1] and float(lines[-1].split("1 cell = ")[1].split()[0]) > 5.0


def test_plan_editor_places_the_plans_fence_and_rally_about_its_home():
    from groundnav.formats.mission_file import load_mission
    from groundnav.ui.mission_edit import MissionEditor

    from pathlib import Path

    plan = Path(__file__).resolve().parents[3] / "missions" / "loop-fenced.plan"
    fields = MissionEditor(load_mission(plan)).local_fence_rally()
    (inclusion, corners), = fields["fence_polygons_ne_m"]
    assert inclusion and [round(c) for c in corners[0]] == [-20, -20] and [round(c) for c in corners[2]] == [50, 50]
    ((_, n, e, r),) = fields["fence_circles_ne_m"]
    assert (round(n), round(e), r) == (45, 45, 3.0)
    assert [tuple(round(c) for c in p) for p in fields["rally_ne_m"]] == [(15, 40)]
    assert MissionEditor().local_fence_rally() == {}
