"""`groundnav mission upload FILE | download FILE | clear | start`: mission transfer from the shell.

Files are QGC ``.plan`` or ``QGC WPL 110`` ``.waypoints`` (`groundnav.formats`); the
transfers are the sans-IO machines of `groundnav.protocol.mission` driven over the
link. A ``.plan`` carries the mission, the geofence and the rally points: upload
sends each as its own MAV_MISSION_TYPE (mission first; a refusal stops there) and
download fetches all three. Each exits 0 only when the vehicle accepted.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from groundnav.commands.common import EXIT_FAILED, EXIT_OK, CommandFailed, add_link_options, connect, progress

if TYPE_CHECKING:
    from groundnav.model.mission import MissionItem
    from groundnav.model.telemetry import VehicleSnapshot
    from groundnav.protocol.mission import TransferOptions, TransferResult
    from groundnav.station import Station

#: Overall safety limit per item on top of the machines' own per-item timeouts, s.
_LIMIT_PER_ITEM_S = 6.0
_HOME_POSITION_ID = 242
_HOME_WAIT_S = 2.0
#: PX4's multicopter cruise speed: the `.plan` speed when the mission has no DO_CHANGE_SPEED (as QGC).
_CRUISE_PARAM = "MPC_XY_CRUISE"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``mission`` and its subcommands."""
    parser = subparsers.add_parser("mission", help="upload, download, clear or start the vehicle's mission",
                                   description="Mission transfer to and from the vehicle.")
    sub = parser.add_subparsers(dest="mission_command", required=True, metavar="ACTION")
    upload = sub.add_parser("upload", help="upload a .plan (mission, fence, rally) or .waypoints file",
                            description="Validate a mission file and upload it to the vehicle: a .plan's "
                                        "mission, geofence and rally points, each reported on its own line.")
    upload.add_argument("file", type=Path, metavar="FILE", help=".plan, .waypoints, .txt or .mission file")
    download = sub.add_parser("download", help="download the vehicle's mission (.plan: and fence, rally) to a file",
                              description="Download the vehicle's mission and save it (format by extension); "
                                          "a .plan also gets the vehicle's geofence and rally points.")
    download.add_argument("file", type=Path, metavar="FILE", help="where to save (.plan or .waypoints)")
    sub.add_parser("clear", help="clear the vehicle's mission", description="Clear the vehicle's mission.")
    start = sub.add_parser("start", help="start (or resume) the mission",
                           description="Switch the vehicle to mission mode (PX4 AUTO.MISSION).")
    start.add_argument("--item", type=int, metavar="N", help="make item N current first")
    for p in (upload, download, sub.choices["clear"], start):
        add_link_options(p)
        p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of every ``mission`` subcommand."""
    handler = {"upload": _upload, "download": _download, "clear": _clear, "start": _start}[args.mission_command]
    return handler(args)


def _log_name(args: argparse.Namespace) -> str:
    return f"mission-{args.mission_command}"


class _Progress:
    """Prints transfer progress on stderr: a rewritten line on a terminal, every 10 % otherwise."""

    def __init__(self, verb: str) -> None:
        self.verb = verb
        self._last_decile = -1
        self._tty = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if self._tty:
            end = "\n" if done >= total else ""
            print(f"\r{self.verb} {done}/{total}", end=end, file=sys.stderr, flush=True)
            return
        decile = 10 if total == 0 else done * 10 // total
        if decile != self._last_decile:
            self._last_decile = decile
            progress(f"{self.verb} {done}/{total}")


def _own_ids(station: Station) -> TransferOptions:
    """Our (system, component): the vehicle's messages for another ground station are not ours."""
    link = station.config.link
    return {"own_system": link.source_system, "own_component": link.source_component}


def _report(result: TransferResult) -> int:
    print(str(result))
    return EXIT_OK if result.ok else EXIT_FAILED


def _upload(args: argparse.Namespace) -> int:
    from groundnav.formats.errors import FileFormatError
    from groundnav.formats.mission_file import PLAN_EXTENSIONS, load_mission
    from groundnav.model.geofence import transfer_lists
    from groundnav.model.mission import MissionValidationError, validate_mission
    from groundnav.protocol.mission import MissionUpload

    try:
        mission = validate_mission(load_mission(args.file))
    except FileFormatError as exc:
        raise CommandFailed(str(exc)) from None
    except MissionValidationError as exc:
        lines = "\n  ".join(str(p) for p in exc.problems)
        raise CommandFailed(f"{args.file}: invalid mission:\n  {lines}") from None
    except OSError as exc:
        raise CommandFailed(f"cannot read {args.file}: {exc.strerror or exc}") from None
    lists = transfer_lists(mission, args.file.suffix.lower() in PLAN_EXTENSIONS)
    progress(f"{args.file}: " + ", ".join(f"{len(items)} {name} items" for name, _, items in lists))
    with connect(args, log_name=_log_name(args)) as (station, sysid):
        for index, (name, kind, items) in enumerate(lists):
            upload = MissionUpload(
                items,
                target_system=sysid,
                target_component=1,
                mission_type=kind,
                on_progress=_Progress("uploaded" if kind == 0 else f"{name} uploaded"),
                **_own_ids(station),
            )
            result = station.run(upload, timeout_s=10.0 + _LIMIT_PER_ITEM_S * max(1, len(items)))
            print(f"{name}: {result}")
            if not result.ok:
                left = [n for n, _, _ in lists[index + 1 :]]
                if left:
                    print(f"not sent (the vehicle keeps its own): {', '.join(left)}")
                return EXIT_FAILED
    return EXIT_OK


def _download(args: argparse.Namespace) -> int:
    from groundnav.formats.mission_file import MISSION_EXTENSIONS, PLAN_EXTENSIONS, save_mission
    from groundnav.model.geofence import plan_from_lists
    from groundnav.model.mission import MissionType, downloaded_plan_meta
    from groundnav.protocol.mission import MissionDownload

    if args.file.suffix.lower() not in MISSION_EXTENSIONS:
        raise CommandFailed(f"{args.file}: unknown extension; use one of {', '.join(MISSION_EXTENSIONS)}")
    kinds = [("mission", MissionType.MISSION)]
    if args.file.suffix.lower() in PLAN_EXTENSIONS:
        kinds += [("fence", MissionType.FENCE), ("rally", MissionType.RALLY)]
    got: dict[str, tuple[MissionItem, ...]] = {}
    with connect(args, log_name=_log_name(args)) as (station, sysid):
        for name, kind in kinds:
            download = MissionDownload(
                target_system=sysid,
                target_component=1,
                mission_type=kind,
                on_progress=_Progress("downloaded" if kind == 0 else f"{name} downloaded"),
                **_own_ids(station),
            )
            result = station.run(download, timeout_s=10.0 + _LIMIT_PER_ITEM_S * 65535)
            if not result.ok:
                print(f"{name}: {result}")
                return EXIT_FAILED
            got[name] = download.items
            print(f"{name}: {result}; {len(download.items)} items")
        home = _vehicle_home(station, sysid)
        meta = downloaded_plan_meta(got["mission"], _vehicle_cruise_mps(station, sysid, got["mission"]))
    if home is None:
        progress("no HOME_POSITION from the vehicle: the file gets no planned home")
    try:
        plan = plan_from_lists(got["mission"], got.get("fence", ()), got.get("rally", ()))
    except ValueError as exc:
        raise CommandFailed(f"the vehicle's list is not a valid fence or rally list: {exc}") from None
    try:
        save_mission(replace(plan, planned_home=home, meta=meta), args.file)
    except (OSError, ValueError) as exc:
        raise CommandFailed(f"cannot save {args.file}: {exc}") from None
    print(f"saved to {args.file}: " + ", ".join(f"{len(got[name])} {name} items" for name, _ in kinds))
    return EXIT_OK


def _vehicle_cruise_mps(station: Station, sysid: int, items: tuple[MissionItem, ...]) -> float | None:
    """The vehicle's MPC_XY_CRUISE, read only when the mission sets no speed itself (None if unread)."""
    from groundnav.model.mission import MavCmd
    from groundnav.protocol.params import ParamRead

    if any(item.command == MavCmd.DO_CHANGE_SPEED for item in items):
        return None
    read = ParamRead(_CRUISE_PARAM, target_system=sysid)
    result = station.run(read, timeout_s=read.timeout_s + 1.0)
    if result is None or not result.ok:
        progress(f"{_CRUISE_PARAM} not read from the vehicle: the file gets the default plan speeds")
        return None
    return result.echoed


def _vehicle_home(station: Station, sysid: int) -> MissionItem | None:
    """The vehicle's home as a planned-home item, asking for HOME_POSITION if none arrived yet."""
    from groundnav.model.mission import planned_home
    from groundnav.protocol.command import CommandSender, request_message

    def has_home(snap: VehicleSnapshot) -> bool:
        return snap.home_lat_deg is not None

    snap = station.snapshot(sysid)
    if snap is None or not has_home(snap):
        cfg = station.config.command
        request = CommandSender(request_message(_HOME_POSITION_ID), target_system=sysid,
                                source_system=station.config.link.source_system,
                                ack_timeout_s=cfg.ack_timeout_s, retries=cfg.retries)
        station.run(request, timeout_s=cfg.ack_timeout_s * (cfg.retries + 2))
        snap = station.wait_for(sysid, has_home, _HOME_WAIT_S)
    if snap is None:
        return None
    return planned_home(snap.home_lat_deg, snap.home_lon_deg, snap.home_alt_amsl_m)


def _clear(args: argparse.Namespace) -> int:
    from groundnav.protocol.mission import MissionClear

    with connect(args, log_name=_log_name(args)) as (station, sysid):
        clear = MissionClear(target_system=sysid, target_component=1,
                             **_own_ids(station))
        result = station.run(clear, timeout_s=30.0)
    return _report(result)


def _start(args: argparse.Namespace) -> int:
    from groundnav.commands.action import send_command
    from groundnav.protocol.command import mission_start
    from groundnav.protocol.mission import MissionSetCurrent

    if args.item is not None and args.item < 0:
        raise CommandFailed(f"--item must be >= 0, got {args.item}")
    with connect(args, log_name=_log_name(args)) as (station, sysid):
        if args.item is not None:
            current = MissionSetCurrent(args.item, target_system=sysid, target_component=1,
                                        **_own_ids(station))
            result = station.run(current, timeout_s=30.0)
            print(str(result))
            if not result.ok:
                return EXIT_FAILED
        return send_command(station, sysid, mission_start())
