"""`.plan` geoFence / rallyPoints as domain types (issue 17): parsed, written, kept, converted."""

import json

import pytest

from groundnav.formats.errors import FileFormatError
from groundnav.formats.plan import format_plan, parse_plan
from groundnav.model.geofence import (
    FenceCircle,
    FencePolygon,
    GeoFence,
    RallyPoint,
    RallyPoints,
    fence_from_items,
    fence_items,
    rally_from_items,
    rally_items,
)
from groundnav.model.mission import Mission, find_problems, waypoint

from .test_plan_format import QGC_PLAN

SQUARE = ((47.399, 8.544), (47.399, 8.548), (47.396, 8.548), (47.396, 8.544))


def _with(fence=None, rally=None) -> str:
    doc = json.loads(QGC_PLAN)
    if fence is not None:
        doc["geoFence"] = fence
    if rally is not None:
        doc["rallyPoints"] = rally
    return json.dumps(doc)


def test_unknown_keys_at_every_level_survive_a_round_trip():
    fence = json.loads(QGC_PLAN)["geoFence"]
    fence["breachReturn"] = [47.3978, 8.5457, 30.0]
    fence["polygons"][0]["colour"] = "red"
    fence["circles"][0]["circle"]["note"] = 1
    fence["circles"][0]["tag"] = [1, 2]
    text = _with(fence, {"points": [[47.3975, 8.545, 30]], "version": 2, "future": True})
    m = parse_plan(text)
    assert m.fence.extra == {"breachReturn": [47.3978, 8.5457, 30.0]}
    assert m.fence.polygons[0].extra == {"colour": "red"}
    assert (m.fence.circles[0].extra, m.fence.circles[0].circle_extra) == ({"tag": [1, 2]}, {"note": 1})
    assert m.rally.extra == {"future": True}
    doc = json.loads(format_plan(m))
    assert doc["geoFence"] == fence and doc["rallyPoints"]["future"] is True
    assert parse_plan(format_plan(m)) == m


def test_items_on_the_wire_are_polygon_vertices_then_circles_and_convert_back():
    fence = GeoFence(
        polygons=(FencePolygon(True, SQUARE), FencePolygon(False, SQUARE[:3])),
        circles=(FenceCircle(True, 47.3979, 8.5462, 120.0),),
        extra={"breachReturn": [47.3978, 8.5457, 30.0]},
    )
    items = fence_items(fence)
    assert [i.command for i in items] == [5000] + [5001] * 4 + [5002] * 3 + [5003]
    assert [i.param1 for i in items[1:]] == [4.0] * 4 + [3.0] * 3 + [120.0]
    assert fence_from_items(items) == fence
    rally = RallyPoints((RallyPoint(47.3975, 8.545, 30.0),))
    (item,) = rally_items(rally)
    assert (item.command, item.frame, item.alt_m) == (5100, 3, 30.0)
    assert rally_from_items((item,)) == rally


def test_a_malformed_fence_from_a_vehicle_is_an_error_naming_the_item():
    items = fence_items(GeoFence(polygons=(FencePolygon(True, SQUARE),)))
    with pytest.raises(ValueError, match="fence item 0: polygon of 4.0 vertices, 3 items left"):
        fence_from_items(items[1:])
    with pytest.raises(ValueError, match="rally item 0: command 5001"):
        rally_from_items(items[:1])


@pytest.mark.parametrize(
    ("fence", "path", "fragment"),
    [
        ({"polygons": [{"polygon": [[1, 2], [3, 4], [5, 6]], "version": 1}]}, "geoFence.polygons[0].inclusion", "missing"),
        ({"polygons": [{"inclusion": True, "polygon": [[1, 2, 3]]}]}, "geoFence.polygons[0].polygon[0]", "[lat, lon]"),
        ({"circles": [{"inclusion": True, "circle": {"center": [1, 2]}}]}, "geoFence.circles[0].circle.radius", "missing"),
        ({"circles": [{"inclusion": "yes", "circle": {"center": [1, 2], "radius": 5}}]}, "geoFence.circles[0].inclusion", "true or false"),
        ({"polygons": {}}, "geoFence.polygons", "expected a list"),
    ],
)
def test_a_bad_fence_section_names_its_json_path(fence, path, fragment):
    with pytest.raises(FileFormatError) as info:
        parse_plan(_with(fence))
    assert info.value.json_path == path and fragment in str(info.value)


def test_bad_rally_point_names_its_json_path():
    with pytest.raises(FileFormatError) as info:
        parse_plan(_with(rally={"points": [[47.0, 8.0]], "version": 2}))
    assert info.value.json_path == "rallyPoints.points[0]"


def test_validation_flags_a_two_vertex_polygon_a_bad_radius_and_a_bad_rally_latitude():
    m = Mission(
        items=(waypoint(47.0, 8.0, 10.0),),
        fence=GeoFence(polygons=(FencePolygon(True, SQUARE[:2]),), circles=(FenceCircle(True, 47.0, 8.0, 0.0),)),
        rally=RallyPoints((RallyPoint(95.0, 8.0, 10.0),)),
    )
    problems = [(p.field, p.reason) for p in find_problems(m)]
    assert ("fence", "fence polygon 1: 2 vertices, needs at least 3") in problems
    assert ("fence", "fence circle 1: radius 0.0 m, must be > 0") in problems
    assert ("rally", "rally point 1: latitude 95.0 outside [-90, 90]") in problems
