"""Read QGroundControl ``.plan`` and ``.waypoints`` files into autopilot mission items.

The simulator never imports the ground station, so this is a small reader of
its own: enough of both formats to fly what the ground station writes (simple
items; complex items such as surveys are refused with a clear message). Both
formats carry a home position, which `vehicle-sim eval PATH` uses as the site.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from vehicle_sim.autopilot.mission import POSITION_FRAMES, MissionItem
from vehicle_sim.files import MAX_MISSION_BYTES, UnreadableFile, check_structure, read_text
from vehicle_sim.geodesy import Home


class MissionFileError(ValueError):
    """A mission file cannot be read; the message names the file and what was wrong."""


@dataclass(frozen=True, slots=True)
class MissionFile:
    """A mission read from disk.

    Attributes:
        items: the mission items, seq from 0.
        home: the planned home position (None when the file has none).
    """

    items: tuple[MissionItem, ...]
    home: Home | None


def _item(seq: int, frame: int, command: int, params: list[float], autocontinue: bool) -> MissionItem:
    p1, p2, p3, p4, lat, lon, alt = params
    positional = frame in POSITION_FRAMES
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=int(seq == 0),
        autocontinue=int(autocontinue),
        param1=p1,
        param2=p2,
        param3=p3,
        param4=p4,
        x=round(lat * 1e7) if positional else round(lat),
        y=round(lon * 1e7) if positional else round(lon),
        z=alt,
    )


def _home(lat: float, lon: float, alt: float, source: str) -> Home:
    try:
        return Home(lat, lon, alt)
    except ValueError as exc:
        raise MissionFileError(f"{source}: bad home position: {exc}") from None


def _check(text: str, source: str, syntax: Literal["text", "json"]) -> None:
    try:
        check_structure(text, source, syntax)
    except UnreadableFile as exc:
        raise MissionFileError(str(exc)) from None


def parse_waypoints(text: str, source: str = "<text>") -> MissionFile:
    """Parse QGC WPL 110 text; the first row is home, the rest the mission.

    Raises:
        MissionFileError: naming the line that is wrong.
    """
    _check(text, source, "text")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise MissionFileError(f"{source}: not a QGC WPL 110 file (first line must be 'QGC WPL 110')")
    rows: list[tuple[int, list[float]]] = []
    for n, line in enumerate(lines[1:], start=2):
        cols = line.split()
        if len(cols) != 12:
            raise MissionFileError(f"{source}: line {n}: expected 12 columns, got {len(cols)}")
        try:
            values = [float(c) for c in cols]
        except ValueError:
            raise MissionFileError(f"{source}: line {n}: non-numeric column") from None
        rows.append((n, values))
    if not rows:
        raise MissionFileError(f"{source}: no home row")
    _, h = rows[0]
    home = _home(h[8], h[9], h[10], source)
    items = []
    for seq, (n, v) in enumerate(rows[1:]):
        if not all(math.isfinite(x) for x in (v[2], v[3], v[11])):
            raise MissionFileError(f"{source}: line {n}: frame, command and autocontinue must be numbers")
        items.append(_item(seq, int(v[2]), int(v[3]), v[4:11], bool(v[11])))
    return MissionFile(tuple(items), home)


def parse_plan(text: str, source: str = "<text>") -> MissionFile:
    """Parse QGroundControl .plan JSON (simple items only).

    Raises:
        MissionFileError: naming the item or key that is wrong.
    """
    _check(text, source, "json")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{source}: not JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError(f"{source}: not a .plan file (fileType must be 'Plan')")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionFileError(f"{source}: missing mission.items")
    home = None
    planned = mission.get("plannedHomePosition")
    if planned is not None:
        if not (isinstance(planned, list) and len(planned) == 3 and all(isinstance(x, (int, float)) for x in planned)):
            raise MissionFileError(f"{source}: mission.plannedHomePosition must be [lat, lon, alt]")
        home = _home(float(planned[0]), float(planned[1]), float(planned[2]), source)
    items = []
    for i, raw in enumerate(mission["items"]):
        where = f"{source}: mission.items[{i}]"
        if not isinstance(raw, dict):
            raise MissionFileError(f"{where}: must be an object")
        if raw.get("type") != "SimpleItem":
            raise MissionFileError(f"{where}: item type {raw.get('type')!r} not supported (simple items only)")
        params = raw.get("params")
        if not (isinstance(params, list) and len(params) == 7):
            raise MissionFileError(f"{where}: params must be a list of 7")
        values = []
        for p in params:
            if p is None:
                values.append(math.nan)
            elif isinstance(p, (int, float)) and not isinstance(p, bool):
                values.append(float(p))
            else:
                raise MissionFileError(f"{where}: params must be numbers or null")
        frame, command = raw.get("frame"), raw.get("command")
        if not (isinstance(frame, int) and isinstance(command, int)):
            raise MissionFileError(f"{where}: frame and command must be integers")
        items.append(_item(len(items), frame, command, values, bool(raw.get("autoContinue", True))))
    return MissionFile(tuple(items), home)


def read_mission_file(path: str | Path) -> MissionFile:
    """Read a ``.plan`` or ``.waypoints`` file (chosen by its suffix).

    Raises:
        MissionFileError: unreadable file, unknown suffix or bad content.
    """
    path = Path(path)
    parsers = {".plan": parse_plan, ".waypoints": parse_waypoints}
    if path.suffix not in parsers:
        raise MissionFileError(f"{path}: unknown mission file type (expected .plan or .waypoints)")
    try:
        text = read_text(path, MAX_MISSION_BYTES)
    except OSError as exc:
        raise MissionFileError(f"{path}: cannot read: {exc}") from None
    except UnreadableFile as exc:
        raise MissionFileError(str(exc)) from None
    return parsers[path.suffix](text, str(path))
