"""QGC .plan files: QGC-written input, round trips, every malformed-input branch."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from groundnav.formats.errors import FileFormatError
from groundnav.formats.plan import format_plan, parse_plan, read_plan, write_plan
from groundnav.model.geofence import FenceCircle, RallyPoint
from groundnav.model.mission import (
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    PlanMeta,
    find_problems,
    planned_home,
    waypoint,
)

# As QGroundControl 4.x saves a plan: sorted keys, null for unset params, doJumpId from 1,
# Altitude keys only on positional items, a DO_JUMP that names a doJumpId.
QGC_PLAN = """{
    "fileType": "Plan",
    "geoFence": {
        "circles": [
            {"circle": {"center": [47.3979, 8.5462], "radius": 25.5}, "inclusion": false, "version": 1}
        ],
        "polygons": [
            {"inclusion": true, "polygon": [[47.399, 8.544], [47.399, 8.548], [47.396, 8.548], [47.396, 8.544]], "version": 1}
        ],
        "version": 2
    },
    "groundStation": "QGroundControl",
    "mission": {
        "cruiseSpeed": 15,
        "firmwareType": 12,
        "globalPlanAltitudeMode": 1,
        "hoverSpeed": 5,
        "items": [
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 15,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 22,
                "doJumpId": 1,
                "frame": 3,
                "params": [0, 0, 0, null, 47.3977508, 8.5456073, 15],
                "type": "SimpleItem"
            },
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 15,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 2,
                "frame": 3,
                "params": [0, 3, 0, null, 47.3981713, 8.5459017, 15],
                "type": "SimpleItem"
            },
            {
                "autoContinue": true,
                "command": 178,
                "doJumpId": 3,
                "frame": 2,
                "params": [1, 8, -1, 0, 0, 0, 0],
                "type": "SimpleItem"
            },
            {
                "AMSLAltAboveTerrain": null,
                "Altitude": 20,
                "AltitudeMode": 1,
                "autoContinue": true,
                "command": 16,
                "doJumpId": 4,
                "frame": 3,
                "params": [2, 3, 0, 90, 47.3983, 8.5465, 20],
                "type": "SimpleItem"
            },
            {
                "autoContinue": true,
                "command": 177,
                "doJumpId": 5,
                "frame": 2,
                "params": [2, 3, 0, 0, 0, 0, 0],
                "type": "SimpleItem"
            },
            {
                "autoContinue": true,
                "command": 20,
                "doJumpId": 6,
                "frame": 2,
                "params": [0, 0, 0, 0, 0, 0, 0],
                "type": "SimpleItem"
            }
        ],
        "plannedHomePosition": [47.3977508, 8.5456073, 487.9],
        "vehicleType": 2,
        "version": 2
    },
    "rallyPoints": {
        "points": [[47.3975, 8.5450, 30]],
        "version": 2
    },
    "version": 1
}
"""


def test_qgc_plan_reads_items_home_fence_and_rally():
    m = parse_plan(QGC_PLAN)
    assert m.planned_home == planned_home(47.3977508, 8.5456073, 487.9)
    assert [i.command for i in m.items] == [22, 16, 178, 16, 177, 20]
    takeoff = m.items[0]
    assert math.isnan(takeoff.param4) and takeoff.alt_m == 15.0
    assert m.items[1] == waypoint(47.3981713, 8.5459017, 15.0)
    assert m.fence.circles == (FenceCircle(False, 47.3979, 8.5462, 25.5),)
    (polygon,) = m.fence.polygons
    assert polygon.inclusion and polygon.vertices[0] == (47.399, 8.544) and len(polygon.vertices) == 4
    assert m.rally.points == (RallyPoint(47.3975, 8.545, 30.0),)
    assert m.meta == PlanMeta(ground_station="QGroundControl", cruise_speed_mps=15, hover_speed_mps=5)
    assert find_problems(m) == []


def test_do_jump_doJumpId_becomes_the_target_index():
    m = parse_plan(QGC_PLAN)
    jump = m.items[4]
    assert jump.command == MavCmd.DO_JUMP and jump.param1 == 1.0  # doJumpId 2 is item 1
    written = json.loads(format_plan(m))["mission"]["items"][4]
    assert written["params"][0] == 2 and written["doJumpId"] == 5


def test_plan_round_trip_is_lossless():
    m = parse_plan(QGC_PLAN)
    text = format_plan(m)
    assert parse_plan(text) == m
    assert format_plan(parse_plan(text)) == text


def test_written_plan_has_qgc_structure():
    doc = json.loads(format_plan(parse_plan(QGC_PLAN)))
    assert (doc["fileType"], doc["version"], doc["mission"]["version"]) == ("Plan", 1, 2)
    items = doc["mission"]["items"]
    assert [i["doJumpId"] for i in items] == [1, 2, 3, 4, 5, 6]
    assert items[0]["params"][3] is None  # NaN -> null, as QGC writes it
    assert items[1]["Altitude"] == 15 and items[1]["AltitudeMode"] == 1
    assert "Altitude" not in items[2]  # non-positional
    assert doc["geoFence"]["polygons"][0]["inclusion"] is True
    assert doc["mission"]["plannedHomePosition"] == [47.3977508, 8.5456073, 487.9]


def test_altitude_mode_follows_the_frame():
    items = tuple(
        MissionItem(command=16, frame=f, param2=3, lat_deg=47, lon_deg=8, alt_m=10)
        for f in (MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT)
    )
    doc = json.loads(format_plan(Mission(items=items)))
    assert [i["AltitudeMode"] for i in doc["mission"]["items"]] == [2, 1, 4]


def test_missing_home_fence_and_rally_round_trip_as_none():
    m = Mission(items=(waypoint(47.0, 8.0, 10.0),))
    doc = json.loads(format_plan(m))
    assert doc["mission"]["plannedHomePosition"] == [0, 0, 0]
    assert doc["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert doc["rallyPoints"] == {"points": [], "version": 2}
    assert parse_plan(format_plan(m)) == m


def test_unknown_home_altitude_is_null_and_round_trips():
    m = Mission(planned_home=planned_home(47.0, 8.0, math.nan))
    doc = json.loads(format_plan(m))
    assert doc["mission"]["plannedHomePosition"] == [47.0, 8.0, None]
    assert parse_plan(format_plan(m)) == m
    assert [(p.item_index, p.field) for p in find_problems(m)] == [(None, "planned_home")]


def test_optional_keys_may_be_absent():
    doc = {
        "fileType": "Plan",
        "version": 1,
        "mission": {
            "version": 2,
            "items": [{"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                       "params": [0, 3, 0, 0, 47.0, 8.0, 10]}],
        },
    }
    m = parse_plan(json.dumps(doc))
    assert m.planned_home is None and m.fence is None and m.rally is None and m.meta == PlanMeta()
    assert m.items == (waypoint(47.0, 8.0, 10.0, yaw_deg=0.0),)


def test_unknown_doJumpId_survives_and_is_flagged_by_validation():
    m = Mission(items=(waypoint(47.0, 8.0, 10.0),
                       MissionItem(command=177, frame=2, param1=7, param2=1)))
    back = parse_plan(format_plan(m))
    assert back == m
    assert [(p.item_index, p.field) for p in find_problems(back)] == [(1, "param1")]


def test_write_then_read_file(tmp_path):
    m = parse_plan(QGC_PLAN)
    path = tmp_path / "survey.plan"
    write_plan(m, path)
    assert read_plan(path) == m


def _doc(**mission_overrides):
    doc = json.loads(QGC_PLAN)
    doc["mission"].update(mission_overrides)
    return doc


def _set(doc, path, value):
    target = doc
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return doc


@pytest.mark.parametrize(
    ("path", "value", "json_path", "fragment"),
    [
        (("fileType",), "Mission", "fileType", 'expected "Plan"'),
        (("fileType",), KeyError, "fileType", "missing"),
        (("version",), 2, "version", "unsupported plan version"),
        (("version",), "1", "version", "expected a number"),
        (("groundStation",), 5, "groundStation", "expected a string"),
        (("mission",), KeyError, "mission", "missing"),
        (("mission",), [], "mission", "expected an object"),
        (("mission", "version"), 1, "mission.version", "unsupported version"),
        (("mission", "firmwareType"), "px4", "mission.firmwareType", "expected a number"),
        (("mission", "cruiseSpeed"), None, "mission.cruiseSpeed", "expected a number"),
        (("mission", "plannedHomePosition"), [47.0, 8.0], "mission.plannedHomePosition", "expected [lat, lon, alt_amsl]"),
        (("mission", "plannedHomePosition"), [47.0, "8", 3], "mission.plannedHomePosition[1]", "expected a number"),
        (("mission", "items"), KeyError, "mission.items", "missing"),
        (("mission", "items"), {}, "mission.items", "expected a list"),
        (("mission", "items", 2), 42, "mission.items[2]", "expected an object"),
        (("mission", "items", 2, "type"), KeyError, "mission.items[2].type", "missing"),
        (("mission", "items", 2, "type"), "FancyItem", "mission.items[2].type", "unknown item type"),
        (("mission", "items", 1, "command"), 16.5, "mission.items[1].command", "expected an integer"),
        (("mission", "items", 1, "command"), True, "mission.items[1].command", "expected a number"),
        (("mission", "items", 1, "command"), 70000, "mission.items[1].command", "outside 0..65535"),
        (("mission", "items", 1, "frame"), KeyError, "mission.items[1].frame", "missing"),
        (("mission", "items", 1, "frame"), 256, "mission.items[1].frame", "outside 0..255"),
        (("mission", "items", 1, "params"), [0, 3, 0], "mission.items[1].params", "list of 7"),
        (("mission", "items", 1, "params"), "0,3", "mission.items[1].params", "list of 7"),
        (("mission", "items", 1, "params", 4), "47.3", "mission.items[1].params[4]", "expected a number"),
        (("mission", "items", 1, "autoContinue"), 1, "mission.items[1].autoContinue", "expected true or false"),
        (("mission", "items", 1, "doJumpId"), 1, "mission.items[1].doJumpId", "used twice"),
        (("mission", "items", 1, "doJumpId"), "2", "mission.items[1].doJumpId", "expected a number"),
        (("geoFence",), [1, 2], "geoFence", "expected an object"),
        (("rallyPoints",), "none", "rallyPoints", "expected an object"),
    ],
)
def test_malformed_plan_names_the_json_path(path, value, json_path, fragment):
    doc = _set(json.loads(QGC_PLAN), path, value)
    with pytest.raises(FileFormatError) as info:
        parse_plan(json.dumps(doc), source="bad.plan")
    err = info.value
    assert err.json_path == json_path
    assert fragment in err.reason
    assert str(err).startswith(f"bad.plan: {json_path}: ")


def test_complex_item_is_refused_with_its_name():
    doc = json.loads(QGC_PLAN)
    doc["mission"]["items"][3] = {"type": "ComplexItem", "complexItemType": "survey", "version": 5}
    with pytest.raises(FileFormatError) as info:
        parse_plan(json.dumps(doc))
    assert info.value.json_path == "mission.items[3]"
    assert "survey" in info.value.reason and "ComplexItem" in info.value.reason


def test_top_level_must_be_an_object():
    with pytest.raises(FileFormatError) as info:
        parse_plan("[1, 2]")
    assert info.value.json_path == "$"


def test_invalid_json_names_the_line():
    text = QGC_PLAN.replace('"command": 178,', '"command": 178')
    with pytest.raises(FileFormatError) as info:
        parse_plan(text, source="broken.plan")
    assert info.value.line == text[: text.index('"command": 178')].count("\n") + 2
    assert "invalid JSON" in info.value.reason


def test_an_unterminated_string_is_reported_whole_with_its_column():
    with pytest.raises(FileFormatError) as info:
        parse_plan('{"fileType": "Plan', source="cut.plan")
    assert str(info.value) == (
        "cut.plan:1: invalid JSON: unterminated string starting at column 14 "
        "(a .plan file is QGroundControl's JSON plan)"
    )
    assert str(info.value).count("cut.plan") == 1


def test_nan_inside_fence_is_refused():
    text = QGC_PLAN.replace('"radius": 25.5', '"radius": NaN')
    with pytest.raises(FileFormatError) as info:
        parse_plan(text)
    assert info.value.json_path == "geoFence.circles[0].circle.radius"


def test_non_utf8_file_is_a_format_error(tmp_path):
    path = tmp_path / "bad.plan"
    path.write_bytes(b'{"fileType": "Pl\xe4n"}')
    with pytest.raises(FileFormatError, match="not UTF-8"):
        read_plan(path)


_value = st.floats(min_value=-1e9, max_value=1e9) | st.just(math.nan)
_items = st.builds(
    MissionItem,
    command=st.sampled_from([16, 22, 20, 177, 178, 93, 4000]),
    frame=st.integers(0, 255),
    param1=_value,
    param2=_value,
    param3=_value,
    param4=_value,
    lat_deg=_value,
    lon_deg=_value,
    alt_m=_value,
    autocontinue=st.booleans(),
)
_coordinate = st.floats(min_value=-90, max_value=90)


@settings(max_examples=150, deadline=None)
@given(
    items=st.lists(_items, max_size=8),
    home=st.none() | st.builds(planned_home, _coordinate, _coordinate, _value),
)
def test_plan_round_trip_is_lossless_for_any_values(items, home):
    assume(home is None or (home.lat_deg, home.lon_deg, home.alt_m) != (0.0, 0.0, 0.0))
    m = Mission(items=tuple(items), planned_home=home)
    assert parse_plan(format_plan(m)) == m
