"""`groundnav param list|get|set|save`: the vehicle's parameters with their metadata.

Each command reads the vehicle's identity and parameter metadata first (from the cache,
keyed by UID and firmware version, or by FTP), so a value is checked against the
vehicle's own range before anything is sent. ``param get NAME --json`` prints one object
with exactly the keys of `JSON_KEYS` (unknown values are null); a glob (``MPC_*``)
prints a list of such objects. Exit codes of ``param set``: 0 confirmed, 2 refused here
without sending (outside the metadata's range, or not an integer for an integer
parameter), 1 refused by the vehicle (with its reason) or no answer.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import struct
from pathlib import Path
from typing import TYPE_CHECKING, Any

from groundnav.commands.common import EXIT_FAILED, EXIT_OK, CommandFailed, add_link_options, connect, progress

if TYPE_CHECKING:
    from groundnav.model.param_meta import ParamMeta
    from groundnav.protocol.param_fetch import ParamValue, VehicleParams

#: The keys of one parameter in ``--json`` output, in order.
JSON_KEYS = ("name", "value", "type", "default", "min", "max", "units", "description")
#: `param set` exit code when the value is refused before sending.
EXIT_REFUSED_HERE = 2


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``param`` and its subcommands."""
    parser = subparsers.add_parser(
        "param", help="list, read, set, save or load vehicle parameters",
        description="The vehicle's parameters with their ranges, units and descriptions (from the vehicle's "
        "parameter metadata, cached per vehicle UID and firmware version).",
    )  # fmt: skip
    sub = parser.add_subparsers(dest="param_command", metavar="SUBCOMMAND", required=True)
    listing = sub.add_parser("list", help="print parameters (all, or those matching the globs)",
                             description="Fetch every parameter and print those matching NAME globs.")
    listing.add_argument("names", nargs="*", metavar="GLOB", help="name globs such as 'MPC_*' (default all)")
    get = sub.add_parser("get", help="print one parameter (or those matching a glob) with its metadata",
                         description="Read parameters by name or glob and print value, range, units, description.")
    get.add_argument("names", nargs="+", metavar="NAME", help="parameter name or glob")
    set_ = sub.add_parser("set", help="set one parameter (checked against its range first)",
                          description="Set a parameter. Exit 2 without sending when the value is outside the "
                          "metadata's range, 1 when the vehicle refuses it, 0 when it echoes it.")
    set_.add_argument("name", metavar="NAME")
    set_.add_argument("value", metavar="VALUE", help="the new value (a number)")
    save = sub.add_parser("save", help="save every parameter to a file",
                          description="Fetch every parameter and write FILE: MAVProxy's NAME VALUE lines for "
                          "*.parm, QGC's .params layout otherwise.")
    save.add_argument("file", type=Path, metavar="FILE")
    for p in (listing, get, set_, save):
        if p is not save:
            p.add_argument("--json", action="store_true", help="print only JSON on stdout")
        p.add_argument("--cache-dir", type=Path, metavar="DIR",
                       help="parameter metadata cache (default $GROUNDNAV_CACHE_DIR, $XDG_CACHE_HOME/groundnav "
                       "or ~/.cache/groundnav)")
        p.add_argument("--no-cache", action="store_true", help="fetch the metadata even when it is cached")
        add_link_options(p)
        p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``groundnav param ...``."""
    try:
        if args.param_command == "set":
            return _set(args)
        return _show(args) if args.param_command in ("list", "get") else _save(args)
    except (CommandFailed, TimeoutError) as exc:
        if not getattr(args, "json", False):
            raise
        print(json.dumps({"error": str(exc)}))
        progress(f"groundnav param {args.param_command}: {exc}")
        return EXIT_FAILED


def _cache(args: argparse.Namespace) -> Any:
    from groundnav.formats.param_cache import ParamCache

    return None if args.no_cache else ParamCache(args.cache_dir)


def _fetch(args: argparse.Namespace, station: Any, sysid: int, values: bool) -> VehicleParams:
    from groundnav.protocol.param_fetch import fetch_vehicle_params

    shown = [0]

    def on_progress(got: int, count: int) -> None:
        if got == count or got - shown[0] >= max(1, count // 4):
            shown[0] = got
            progress(f"parameters {got}/{count}")

    fetched = fetch_vehicle_params(station, sysid, _cache(args), values=values, on_progress=on_progress, on_note=progress)
    if values and not fetched.complete:
        raise CommandFailed(f"parameter download incomplete: {fetched.text[-1]}")
    return fetched


def _number(x: float) -> float | None:
    return None if math.isnan(x) else x


def float32_text(value: float) -> float:
    """The shortest decimal that is the same float32 (a REAL32 0.1 arrives as 0.10000000149...)."""
    exact = struct.pack("<f", value)
    for digits in range(1, 10):
        shortest = float(f"{value:.{digits}g}")
        if struct.pack("<f", shortest) == exact:
            return shortest
    return value


def param_json(name: str, value: float, is_int: bool, meta: ParamMeta | None) -> dict[str, Any]:
    """One parameter as `JSON_KEYS` (the values of unknown metadata are null)."""
    from groundnav.model.param_meta import ParamMeta

    meta = meta or ParamMeta(name)
    return {
        "name": name,
        "value": int(value) if is_int else float32_text(value),
        "type": "INT32" if is_int else "REAL32",
        "default": _number(meta.default),
        "min": _number(meta.min),
        "max": _number(meta.max),
        "units": meta.units or None,
        "description": meta.description or None,
    }


def _line(name: str, value: float, is_int: bool, meta: ParamMeta | None) -> str:
    if is_int:
        shown = str(int(value))
    elif meta is not None and meta.decimals is not None:
        shown = f"{value:.{meta.decimals}f}"
    else:
        shown = f"{float32_text(value):g}"
    parts = [f"{name:<16} {shown:>12}"]
    if meta:
        label = meta.value_name(value)
        parts.append(f"({label})" if label else "")
        rng = meta.range_text()
        parts.append(f"[{rng}]" if rng else "")
        parts.append(meta.description)
    return "  ".join(p for p in parts if p)


def _show(args: argparse.Namespace) -> int:
    from groundnav.protocol.params import ParamRead

    globs = [g.upper() for g in args.names] or ["*"]
    exact = args.param_command == "get" and not any(ch in g for g in globs for ch in "*?[")
    with connect(args, f"param-{args.param_command}") as (station, sysid):
        fetched = _fetch(args, station, sysid, values=not exact)
        rows: list[tuple[str, float, bool]] = []
        if exact:  # by name: one PARAM_REQUEST_READ each, no full download
            for name in globs:
                if fetched.metadata and name not in fetched.metadata:
                    raise CommandFailed(f"{name} is not a parameter of vehicle {sysid} (not in its metadata)")
                read = ParamRead(name, sysid)
                result = station.run(read, timeout_s=10.0)
                if not result.ok:
                    raise CommandFailed(f"{name}: {result.text} (is it a parameter of this vehicle?)")
                rows.append((name, result.echoed, bool(read.answer_is_int)))
        else:
            rows = [(v.name, v.value, v.is_int) for v in fetched.values.values()
                    if any(fnmatch.fnmatchcase(v.name, g) for g in globs)]  # fmt: skip
            if not rows and args.param_command == "get":
                raise CommandFailed(f"no parameter matches {' '.join(args.names)}")
    if args.json:
        objects = [param_json(n, v, i, fetched.metadata.get(n)) for n, v, i in rows]
        single = args.param_command == "get" and exact and len(objects) == 1
        print(json.dumps(objects[0] if single else objects, indent=2))
    else:
        for name, value, is_int in rows:
            print(_line(name, value, is_int, fetched.metadata.get(name)))
    return EXIT_OK


def _set(args: argparse.Namespace) -> int:
    from groundnav.protocol.params import ParamRead, ParamSet

    name = args.name.upper()
    try:
        value = float(args.value)
    except ValueError:
        raise CommandFailed(f"{name}: {args.value!r} is not a number") from None
    with connect(args, "param-set") as (station, sysid):
        fetched = _fetch(args, station, sysid, values=False)
        meta = fetched.metadata.get(name)
        if fetched.metadata and meta is None:
            raise CommandFailed(f"{name} is not a parameter of vehicle {sysid} (not in its metadata): not sent")
        if meta is not None:
            problem = meta.check(value)
            if problem:
                progress(f"groundnav param set: {problem}: not sent")
                if args.json:
                    print(json.dumps({"name": name, "ok": False, "sent": False, "text": problem}))
                return EXIT_REFUSED_HERE
            is_int = meta.is_int
        else:  # no metadata: the vehicle's PARAM_VALUE tells the type; the vehicle judges the range
            read = ParamRead(name, sysid)
            current = station.run(read, timeout_s=10.0)
            if not current.ok:
                raise CommandFailed(f"{name}: {current.text} (is it a parameter of this vehicle?)")
            is_int = bool(read.answer_is_int)
            progress(f"{name}: no metadata from the vehicle: its range is not checked here")
        result = station.run(ParamSet(name, value, is_int, sysid), timeout_s=15.0)
    if args.json:
        print(json.dumps({"name": name, "ok": result.ok, "sent": True, "value": _number(result.echoed), "text": result.text}))
    else:
        print(f"{name}: {result.text}")
    return EXIT_OK if result.ok else EXIT_FAILED


def _save(args: argparse.Namespace) -> int:
    from groundnav.formats.params import write_params

    with connect(args, "param-save") as (station, sysid):
        fetched = _fetch(args, station, sysid, values=True)
    values: list[tuple[str, float, bool]] = [(v.name, v.value, v.is_int) for v in fetched.values.values()]
    try:
        write_params(args.file, values, sysid=sysid)
    except OSError as exc:
        raise CommandFailed(f"cannot write {args.file}: {exc}") from None
    print(f"saved {len(values)} parameters to {args.file}")
    return EXIT_OK
