"""QGroundControl `.plan` missions (JSON), read and written.

Read: `fileType "Plan"`, `version 1`; `mission` (version 2) with `plannedHomePosition
[lat, lon, alt_amsl]` and `SimpleItem`s (`command`, `frame`, `params[7]` with JSON
null for NaN, `autoContinue`, optional `doJumpId`); `geoFence` (polygons with
`inclusion`, `polygon`, `version`; circles with `inclusion`, `circle: {center, radius}`,
`version`) and `rallyPoints` (`points` [lat, lon, alt], `version`) as the domain types of
`model.geofence`, unknown keys kept. A `ComplexItem` (survey, corridor, structure scan) is refused with
the item named, never dropped. Written the way QGC writes it (sorted keys, 4-space
indent, `Altitude`/`AltitudeMode`/`AMSLAltAboveTerrain` on positional items,
`doJumpId` = index + 1), so QGC and MAVSDK read it back.

DO_JUMP param1 is the target's `doJumpId` in the file and the target item index in the
model. An empty fence and rally object are read as None, and a missing planned home is
written as `[0, 0, 0]` and read back as None, so a round trip is lossless.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

from groundnav.formats.files import check_structure, write_text_atomic
from groundnav.formats.common import map_jump_targets, read_and_parse
from groundnav.formats.errors import FileFormatError
from groundnav.model.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint, RallyPoints
from groundnav.model.mission import (
    GLOBAL_FRAMES,
    MavFrame,
    Mission,
    MissionItem,
    PlanMeta,
    planned_home,
)

_EMPTY_FENCE: dict[str, Any] = {"circles": [], "polygons": [], "version": 2}
_EMPTY_RALLY: dict[str, Any] = {"points": [], "version": 2}
#: QGC AltitudeMode per frame: 1 relative, 2 absolute (AMSL), 4 terrain frame.
_ALTITUDE_MODE = {
    MavFrame.GLOBAL: 2,
    MavFrame.GLOBAL_INT: 2,
    MavFrame.GLOBAL_RELATIVE_ALT: 1,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: 1,
    MavFrame.GLOBAL_TERRAIN_ALT: 4,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: 4,
}


class _Reader:
    """Typed access to parsed JSON that names the JSON path on any mismatch."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, reason: str) -> FileFormatError:
        return FileFormatError(self.source, reason, json_path=path)

    def obj(self, value: Any, path: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, found {_kind(value)}")
        return value

    def key(self, parent: dict[str, Any], key: str, path: str) -> Any:
        if key not in parent:
            raise self.fail(f"{path}.{key}" if path else key, "missing")
        return parent[key]

    def number(self, value: Any, path: str, allow_null: bool = False) -> float:
        if value is None and allow_null:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number, found {_kind(value)}")
        return float(value)

    def integer(self, value: Any, path: str) -> int:
        number = self.number(value, path)
        if not (math.isfinite(number) and number == int(number)):
            raise self.fail(path, f"expected an integer, found {value!r}")
        return int(number)


def parse_plan(text: str, source: str = "<text>") -> Mission:
    """Parse `.plan` JSON text.

    Args:
        text: The file contents.
        source: Name used in error messages.

    Returns:
        The mission with planned home, fence, rally and plan settings.

    Raises:
        FileFormatError: Invalid JSON (names the line), nesting or a number beyond
            `formats.files`' limits, or wrong structure (names the JSON path, e.g.
            "mission.items[2].params").
    """
    check_structure(text, source, "json")
    try:
        doc = json.loads(text.removeprefix("\ufeff"))
    except json.JSONDecodeError as exc:
        reason = exc.msg.removesuffix(" at").lower()  # "Unterminated string starting at" + position
        raise FileFormatError(
            source,
            f"invalid JSON: {reason} at column {exc.colno} (a .plan file is QGroundControl's JSON plan)",
            line=exc.lineno,
        ) from None
    r = _Reader(source)
    top = r.obj(doc, "$")
    if r.key(top, "fileType", "") != "Plan":
        raise r.fail("fileType", f"expected \"Plan\", found {top['fileType']!r}")
    if r.integer(r.key(top, "version", ""), "version") != 1:
        raise r.fail("version", f"unsupported plan version {top['version']!r}, expected 1")
    ground_station = top.get("groundStation", PlanMeta.ground_station)
    if not isinstance(ground_station, str):
        raise r.fail("groundStation", f"expected a string, found {_kind(ground_station)}")
    mission = r.obj(r.key(top, "mission", ""), "mission")
    if r.integer(r.key(mission, "version", "mission"), "mission.version") != 2:
        raise r.fail("mission.version", f"unsupported version {mission['version']!r}, expected 2")

    defaults = PlanMeta()
    meta = PlanMeta(
        ground_station=ground_station,
        firmware_type=_optional_int(r, mission, "firmwareType", defaults.firmware_type),
        vehicle_type=_optional_int(r, mission, "vehicleType", defaults.vehicle_type),
        cruise_speed_mps=_optional_number(r, mission, "cruiseSpeed", defaults.cruise_speed_mps),
        hover_speed_mps=_optional_number(r, mission, "hoverSpeed", defaults.hover_speed_mps),
        global_plan_altitude_mode=_optional_int(
            r, mission, "globalPlanAltitudeMode", defaults.global_plan_altitude_mode
        ),
    )

    home = None
    if "plannedHomePosition" in mission:
        home_path = "mission.plannedHomePosition"
        position = mission["plannedHomePosition"]
        if not isinstance(position, list) or len(position) != 3:
            raise r.fail(home_path, "expected [lat, lon, alt_amsl]")
        lat, lon, alt = (
            r.number(v, f"{home_path}[{i}]", allow_null=True) for i, v in enumerate(position)
        )
        if (lat, lon, alt) != (0.0, 0.0, 0.0):
            home = planned_home(lat, lon, alt)

    raw_items = r.key(mission, "items", "mission")
    if not isinstance(raw_items, list):
        raise r.fail("mission.items", f"expected a list, found {_kind(raw_items)}")
    items: list[MissionItem] = []
    jump_ids: dict[int, int] = {}
    for index, raw in enumerate(raw_items):
        path = f"mission.items[{index}]"
        item, jump_id = _parse_item(r, raw, path, index)
        if jump_id in jump_ids:
            raise r.fail(f"{path}.doJumpId", f"doJumpId {jump_id} is used twice")
        jump_ids[jump_id] = index
        items.append(item)
    # An unknown doJumpId maps as if ids were index + 1, which is what the writer uses,
    # so even an out-of-range target survives a round trip (and is then reported by
    # validation).
    mapped = map_jump_targets(items, lambda jump_id: jump_ids.get(int(jump_id), jump_id - 1))

    return Mission(
        items=mapped,
        planned_home=home,
        fence=_parse_fence(r, top["geoFence"]) if "geoFence" in top else None,
        rally=_parse_rally(r, top["rallyPoints"]) if "rallyPoints" in top else None,
        meta=meta,
    )


def format_plan(mission: Mission) -> str:
    """Render a mission as `.plan` JSON text, as QGC writes it.

    Args:
        mission: The mission.

    Returns:
        The file contents.
    """
    home = mission.planned_home
    home_position = [0, 0, 0] if home is None else [home.lat_deg, home.lon_deg, home.alt_m]
    home_position = [_number_or_null(v) for v in home_position]
    items = []
    for index, item in enumerate(map_jump_targets(mission.items, lambda item_index: item_index + 1)):
        entry: dict[str, Any] = {
            "autoContinue": bool(item.autocontinue),
            "command": int(item.command),
            "doJumpId": index + 1,
            "frame": int(item.frame),
            "params": [_number_or_null(v) for v in item.params],
            "type": "SimpleItem",
        }
        if item.frame in GLOBAL_FRAMES:
            entry["AMSLAltAboveTerrain"] = None
            entry["Altitude"] = _number_or_null(item.alt_m)
            entry["AltitudeMode"] = _ALTITUDE_MODE[MavFrame(item.frame)]
        items.append(entry)
    meta = mission.meta
    doc = {
        "fileType": "Plan",
        "geoFence": _EMPTY_FENCE if mission.fence is None else _fence_json(mission.fence),
        "groundStation": meta.ground_station,
        "mission": {
            "cruiseSpeed": meta.cruise_speed_mps,
            "firmwareType": meta.firmware_type,
            "globalPlanAltitudeMode": meta.global_plan_altitude_mode,
            "hoverSpeed": meta.hover_speed_mps,
            "items": items,
            "plannedHomePosition": home_position,
            "vehicleType": meta.vehicle_type,
            "version": 2,
        },
        "rallyPoints": _EMPTY_RALLY if mission.rally is None else _rally_json(mission.rally),
        "version": 1,
    }
    return json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n"


def read_plan(path: str | os.PathLike[str]) -> Mission:
    """Read a `.plan` file.

    Args:
        path: The file.

    Returns:
        The mission.

    Raises:
        FileFormatError: The file is malformed (names the line or JSON path).
        OSError: The file cannot be read.
    """
    return read_and_parse(path, parse_plan)


def write_plan(mission: Mission, path: str | os.PathLike[str]) -> None:
    """Write a `.plan` file atomically.

    Args:
        mission: The mission.
        path: The file to create or replace.

    Raises:
        OSError: The file could not be written; an existing file is unchanged.
    """
    write_text_atomic(path, format_plan(mission))


def _parse_item(r: _Reader, raw: Any, path: str, index: int) -> tuple[MissionItem, int]:
    entry = r.obj(raw, path)
    kind = r.key(entry, "type", path)
    if kind == "ComplexItem":
        name = entry.get("complexItemType", "complex item")
        raise r.fail(
            path,
            f"{name!s} is a QGC ComplexItem, which groundnav does not expand; "
            "convert it to waypoints in QGC first",
        )
    if kind != "SimpleItem":
        raise r.fail(f"{path}.type", f"unknown item type {kind!r}")
    command = r.integer(r.key(entry, "command", path), f"{path}.command")
    frame = r.integer(r.key(entry, "frame", path), f"{path}.frame")
    if not 0 <= command <= 65535:
        raise r.fail(f"{path}.command", f"command {command} is outside 0..65535")
    if not 0 <= frame <= 255:
        raise r.fail(f"{path}.frame", f"frame {frame} is outside 0..255")
    params = r.key(entry, "params", path)
    if not isinstance(params, list) or len(params) != 7:
        raise r.fail(f"{path}.params", "expected a list of 7 numbers (null = unset)")
    p = [r.number(v, f"{path}.params[{i}]", allow_null=True) for i, v in enumerate(params)]
    auto_continue = r.key(entry, "autoContinue", path)
    if not isinstance(auto_continue, bool):
        raise r.fail(f"{path}.autoContinue", f"expected true or false, found {_kind(auto_continue)}")
    jump_id = index + 1
    if "doJumpId" in entry:
        jump_id = r.integer(entry["doJumpId"], f"{path}.doJumpId")
    return MissionItem.from_params(command, frame, p, autocontinue=auto_continue), jump_id


def _optional_int(r: _Reader, parent: dict[str, Any], key: str, default: int) -> int:
    return r.integer(parent[key], f"mission.{key}") if key in parent else default


def _optional_number(r: _Reader, parent: dict[str, Any], key: str, default: float) -> float:
    return r.number(parent[key], f"mission.{key}") if key in parent else default


def _extra(obj: dict[str, Any], known: tuple[str, ...], path: str, r: _Reader) -> dict[str, Any]:
    extra = {k: v for k, v in obj.items() if k not in known}
    try:
        json.dumps(extra, allow_nan=False)
    except ValueError:
        raise r.fail(path, "contains NaN or Infinity, which JSON does not allow") from None
    return extra


def _version(r: _Reader, obj: dict[str, Any], path: str, default: int) -> int:
    return r.integer(obj["version"], f"{path}.version") if "version" in obj else default


def _boolean(r: _Reader, obj: dict[str, Any], key: str, path: str) -> bool:
    value = r.key(obj, key, path)
    if not isinstance(value, bool):
        raise r.fail(f"{path}.{key}", f"expected true or false, found {_kind(value)}")
    return value


def _lat_lon(r: _Reader, value: Any, path: str, size: int = 2) -> list[float]:
    if not isinstance(value, list) or len(value) != size:
        raise r.fail(path, "expected [lat, lon]" if size == 2 else "expected [lat, lon, alt]")
    return [_finite(r, v, f"{path}[{i}]") for i, v in enumerate(value)]


def _finite(r: _Reader, value: Any, path: str) -> float:
    number = r.number(value, path)
    if not math.isfinite(number):
        raise r.fail(path, f"expected a finite number, found {value!r}")
    return number


def _list(r: _Reader, obj: dict[str, Any], key: str, path: str) -> list[Any]:
    value = obj.get(key, [])
    if not isinstance(value, list):
        raise r.fail(f"{path}.{key}", f"expected a list, found {_kind(value)}")
    return value


def _parse_fence(r: _Reader, raw: Any) -> GeoFence | None:
    top = r.obj(raw, "geoFence")
    polygons = []
    for i, entry in enumerate(_list(r, top, "polygons", "geoFence")):
        path = f"geoFence.polygons[{i}]"
        entry = r.obj(entry, path)
        vertices = r.key(entry, "polygon", path)
        if not isinstance(vertices, list):
            raise r.fail(f"{path}.polygon", f"expected a list of [lat, lon], found {_kind(vertices)}")
        polygons.append(FencePolygon(
            inclusion=_boolean(r, entry, "inclusion", path),
            vertices=tuple(tuple(_lat_lon(r, v, f"{path}.polygon[{k}]")) for k, v in enumerate(vertices)),  # type: ignore[misc]
            version=_version(r, entry, path, 1),
            extra=_extra(entry, ("inclusion", "polygon", "version"), path, r),
        ))  # fmt: skip
    circles = []
    for i, entry in enumerate(_list(r, top, "circles", "geoFence")):
        path = f"geoFence.circles[{i}]"
        entry = r.obj(entry, path)
        circle = r.obj(r.key(entry, "circle", path), f"{path}.circle")
        lat, lon = _lat_lon(r, r.key(circle, "center", f"{path}.circle"), f"{path}.circle.center")
        circles.append(FenceCircle(
            inclusion=_boolean(r, entry, "inclusion", path),
            lat_deg=lat, lon_deg=lon,
            radius_m=_finite(r, r.key(circle, "radius", f"{path}.circle"), f"{path}.circle.radius"),
            version=_version(r, entry, path, 1),
            extra=_extra(entry, ("inclusion", "circle", "version"), path, r),
            circle_extra=_extra(circle, ("center", "radius"), f"{path}.circle", r),
        ))  # fmt: skip
    fence = GeoFence(tuple(polygons), tuple(circles), _version(r, top, "geoFence", 2),
                     _extra(top, ("polygons", "circles", "version"), "geoFence", r))  # fmt: skip
    return None if fence.empty else fence


def _parse_rally(r: _Reader, raw: Any) -> RallyPoints | None:
    top = r.obj(raw, "rallyPoints")
    points = tuple(
        RallyPoint(*_lat_lon(r, p, f"rallyPoints.points[{i}]", size=3))
        for i, p in enumerate(_list(r, top, "points", "rallyPoints"))
    )
    rally = RallyPoints(points, _version(r, top, "rallyPoints", 2),
                        _extra(top, ("points", "version"), "rallyPoints", r))  # fmt: skip
    return None if rally.empty else rally


def _fence_json(fence: GeoFence) -> dict[str, Any]:
    def circle(c: FenceCircle) -> dict[str, Any]:
        inner = dict(c.circle_extra) | {"center": [c.lat_deg, c.lon_deg], "radius": c.radius_m}
        return dict(c.extra) | {"circle": inner, "inclusion": c.inclusion, "version": c.version}

    return dict(fence.extra) | {
        "circles": [circle(c) for c in fence.circles],
        "polygons": [
            dict(p.extra) | {"inclusion": p.inclusion, "polygon": [list(v) for v in p.vertices], "version": p.version}
            for p in fence.polygons
        ],
        "version": fence.version,
    }


def _rally_json(rally: RallyPoints) -> dict[str, Any]:
    return dict(rally.extra) | {
        "points": [[p.lat_deg, p.lon_deg, p.alt_m] for p in rally.points],
        "version": rally.version,
    }


def _number_or_null(value: float) -> float | None:
    # JSON has no NaN: QGC writes an unset number as null.
    return value if math.isfinite(value) else None


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    return {bool: "a boolean", str: "a string", list: "a list", dict: "an object"}.get(
        type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__
    )
