"""Keyboard mission editing operations (pure, no screen)."""

import math

import pytest

from groundnav.model.mission import Mission, MavCmd, planned_home, waypoint
from groundnav.model.geodesy import geodetic_to_local_ne, local_ne_to_geodetic
from groundnav.ui.mission_edit import CellError, MissionEditor

HOME = planned_home(47.3977419, 8.5455938, 488.0)


def square() -> Mission:
    corners = [(0, 0), (30, 0), (30, 30), (0, 30)]
    items = tuple(waypoint(*local_ne_to_geodetic(n, e, HOME.lat_deg, HOME.lon_deg), 5.0) for n, e in corners)
    return Mission(items=items, planned_home=HOME)


def test_new_waypoints_follow_the_last_one_with_the_default_3m_radius():
    ed = MissionEditor(Mission(planned_home=HOME))
    ed.add()
    ed.add()
    pts, radii = ed.local_waypoints()
    assert radii == (3.0, 3.0)
    assert pts[0] == pytest.approx((10.0, 0.0), abs=1e-6)
    assert pts[1] == pytest.approx((20.0, 0.0), abs=1e-6)
    assert ed.items[1].alt_m == 10.0


def test_insert_move_delete_and_undo_restore_the_original_order():
    ed = MissionEditor(square())
    original = ed.items
    at = ed.insert_after(1)
    assert at == 2 and len(ed.items) == 5
    assert ed.move(2, -1) == 1
    assert ed.items[2] == original[1]
    assert ed.delete(0)
    for _ in range(3):
        assert ed.undo()
    assert ed.items == original
    assert not ed.undo()


def test_move_is_clamped_at_the_ends():
    ed = MissionEditor(square())
    assert ed.move(0, -1) == 0
    assert ed.move(3, 1) == 3
    assert not ed.can_undo


def test_bad_cell_text_raises_naming_row_and_field_and_changes_nothing():
    ed = MissionEditor(square())
    before = ed.mission
    with pytest.raises(CellError) as info:
        ed.set_cell(2, "alt_m", "high")
    assert (info.value.row, info.value.field) == (2, "alt_m")
    assert ed.mission is before


def test_out_of_range_values_are_kept_and_reported_on_their_cell():
    ed = MissionEditor(square())
    ed.set_cell(1, "lat_deg", "95")
    problems = ed.problems()
    assert [(p.item_index, p.field) for p in problems] == [(1, "lat_deg")]
    ed.set_cell(3, "param2", "-1")
    assert (3, "param2") in {(p.item_index, p.field) for p in ed.problems()}


def test_command_cells_accept_names_and_numbers():
    ed = MissionEditor(square())
    ed.set_cell(0, "command", "takeoff")
    assert ed.items[0].command == MavCmd.NAV_TAKEOFF
    ed.set_cell(3, "command", "20")
    assert ed.items[3].command == MavCmd.NAV_RETURN_TO_LAUNCH
    with pytest.raises(CellError):
        ed.set_cell(0, "command", "70000")


def test_range_altitude_change_touches_only_the_range():
    ed = MissionEditor(square())
    assert ed.set_altitude(1, 2, 12.0) == 2
    assert [it.alt_m for it in ed.items] == [5.0, 12.0, 12.0, 5.0]
    with pytest.raises(CellError):
        ed.set_altitude(0, 1, math.inf)


def test_stats_measure_the_loop_from_home():
    ed = MissionEditor(square())
    stats = ed.stats()
    assert stats.distance_m == pytest.approx(90.0, abs=0.01)  # home is the first corner
    assert stats.time_s == pytest.approx(90.0 / 5.0, abs=0.01)


def test_local_plane_round_trip_is_centimetre_exact():
    lat, lon = local_ne_to_geodetic(123.0, -45.0, HOME.lat_deg, HOME.lon_deg)
    n, e = geodetic_to_local_ne(lat, lon, HOME.lat_deg, HOME.lon_deg)
    assert (n, e) == pytest.approx((123.0, -45.0), abs=0.01)
