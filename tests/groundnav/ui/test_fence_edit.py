"""Fence and rally editing as pure operations: rows, references, vertex insert/move/delete, zones."""

import math

import pytest

from groundnav.model.geodesy import geodetic_to_local_ne
from groundnav.model.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint, RallyPoints, fence_problems
from groundnav.ui import fence_edit
from groundnav.ui.fence_edit import FenceEditError, FenceRef, parse_ref
from groundnav.ui.mission_edit import MissionEditor
from groundnav.model.mission import Mission

LAT, LON = 47.3977419, 8.5455938
SQUARE = FencePolygon(True, ((LAT, LON), (LAT, LON + 0.001), (LAT + 0.001, LON + 0.001), (LAT + 0.001, LON)))
FENCE = GeoFence(polygons=(SQUARE,), circles=(FenceCircle(False, LAT, LON, 30.0),))
RALLY = RallyPoints((RallyPoint(LAT, LON, 15.0),))


def test_rows_name_every_vertex_circle_and_rally_point():
    names = [r.ref.text for r in fence_edit.rows(FENCE, RALLY)]
    assert names == ["P1.1", "P1.2", "P1.3", "P1.4", "C1", "R1"]
    assert fence_edit.rows(None, None) == []


@pytest.mark.parametrize(("text", "ref"), [("P1.2", FenceRef("polygon", 0, 1)), ("p3", FenceRef("polygon", 2)),
                                           ("C2", FenceRef("circle", 1)), ("r1", FenceRef("rally", 0))])
def test_references_parse_as_shown(text, ref):
    assert parse_ref(text) == ref and parse_ref(ref.text) == ref


@pytest.mark.parametrize("text", ["P0.1", "P1.0", "Q1", "P1.", "C1.2", "", "R"])
def test_bad_references_are_refused_with_the_forms(text):
    with pytest.raises(FenceEditError, match="P<polygon>.<vertex>"):
        parse_ref(text)


def test_insert_puts_a_vertex_halfway_to_the_next_and_delete_takes_it_out():
    (fence, rally), new = fence_edit.insert_after(FENCE, RALLY, FenceRef("polygon", 0, 0))
    assert new == FenceRef("polygon", 0, 1) and len(fence.polygons[0].vertices) == 5
    lat, lon = fence.polygons[0].vertices[1]
    assert lat == pytest.approx(LAT, abs=1e-8) and lon == pytest.approx(LON + 0.0005, abs=1e-7)  # 1 mm
    fence, _ = fence_edit.delete(fence, rally, new)
    assert fence.polygons[0] == SQUARE


def test_nudge_moves_one_vertex_by_metres_and_nothing_else():
    fence, rally = fence_edit.nudge(FENCE, RALLY, FenceRef("polygon", 0, 2), 1.0, -2.0)
    moved = fence.polygons[0].vertices[2]
    n, e = geodetic_to_local_ne(*moved, *SQUARE.vertices[2])
    assert (n, e) == (pytest.approx(1.0, abs=1e-3), pytest.approx(-2.0, abs=1e-3))
    assert fence.polygons[0].vertices[:2] == SQUARE.vertices[:2] and fence.circles == FENCE.circles and rally == RALLY


def test_circle_centre_radius_and_inclusion_and_rally_altitude():
    fence, rally = fence_edit.move_to(FENCE, RALLY, FenceRef("circle", 0), LAT + 0.01, LON)
    fence, rally = fence_edit.set_size(fence, rally, FenceRef("circle", 0), 55.0)
    fence, rally = fence_edit.set_inclusion(fence, rally, FenceRef("circle", 0), None)
    assert fence.circles[0] == FenceCircle(True, LAT + 0.01, LON, 55.0)
    fence, rally = fence_edit.set_inclusion(fence, rally, FenceRef("polygon", 0, 3), False)  # any vertex names it
    assert not fence.polygons[0].inclusion
    fence, rally = fence_edit.set_size(fence, rally, FenceRef("rally", 0), 22.0)
    assert rally.points[0].alt_m == 22.0


def test_a_polygon_cut_below_three_vertices_is_kept_and_reported_then_goes_with_its_last():
    fence, rally = FENCE, RALLY
    for _ in range(2):
        fence, rally = fence_edit.delete(fence, rally, FenceRef("polygon", 0, 0))
    assert fence_problems(fence) == ["fence polygon 1: 2 vertices, needs at least 3"]
    for _ in range(2):
        fence, rally = fence_edit.delete(fence, rally, FenceRef("polygon", 0, 0))
    assert fence.polygons == () and fence.circles == FENCE.circles


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda: fence_edit.delete(FENCE, RALLY, FenceRef("polygon", 1)), "no P2"),
        (lambda: fence_edit.move_to(FENCE, RALLY, FenceRef("polygon", 0), LAT, LON), "whole polygon"),
        (lambda: fence_edit.move_to(FENCE, RALLY, FenceRef("rally", 0), math.nan, LON), "finite"),
        (lambda: fence_edit.insert_after(FENCE, RALLY, FenceRef("circle", 0)), "circle"),
        (lambda: fence_edit.set_inclusion(FENCE, RALLY, FenceRef("rally", 0), True), "rally point"),
        (lambda: fence_edit.set_size(FENCE, RALLY, FenceRef("polygon", 0, 0), 3.0), "polygon"),
    ],
)
def test_edits_that_name_nothing_or_make_no_sense_are_refused(edit, match):
    with pytest.raises(FenceEditError, match=match):
        edit()


def test_editor_applies_fence_edits_with_undo_and_drops_an_emptied_fence():
    editor = MissionEditor(Mission(fence=GeoFence(circles=FENCE.circles), rally=RALLY))
    editor.edit_fence(lambda f, r: fence_edit.delete(f, r, FenceRef("circle", 0)))
    assert editor.mission.fence is None and editor.mission.rally == RALLY
    with pytest.raises(FenceEditError):
        editor.edit_fence(lambda f, r: fence_edit.delete(f, r, FenceRef("circle", 0)))
    assert editor.undo() and editor.mission.fence.circles == FENCE.circles
