"""`groundnav arm | disarm | takeoff [--alt M] | land | rtl | hold | mode NAME`: one command each.

Each sends a COMMAND_LONG with ACK matching and retries
(`groundnav.protocol.command`) and exits 0 only when the vehicle answers
MAV_RESULT_ACCEPTED.
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from groundnav.commands.common import EXIT_FAILED, EXIT_OK, CommandFailed, add_link_options, connect, progress

if TYPE_CHECKING:
    from groundnav.protocol.command import CommandRequest
    from groundnav.station import Station

_ACTIONS = {
    "arm": "arm the motors",
    "disarm": "disarm the motors (refused in flight unless --force)",
    "takeoff": "take off (to --alt metres above home, else the vehicle's takeoff altitude)",
    "land": "land at the current position",
    "rtl": "return to launch and land",
    "hold": "hold position (PX4 Hold / AUTO.LOITER)",
    "mode": "switch flight mode by PX4 name (HOLD, MISSION, RTL, LAND, POSCTL, ...)",
}
_POSITION_WAIT_S = 3.0
#: How long a refusal's STATUSTEXT may trail its COMMAND_ACK, s.
_REASON_WAIT_S = 0.5


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the action commands."""
    for name, text in _ACTIONS.items():
        parser = subparsers.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        if name == "takeoff":
            parser.add_argument("--alt", type=float, metavar="M", help="target altitude above home, m")
        if name == "disarm":
            parser.add_argument("--force", action="store_true", help="force the disarm even in flight")
        if name == "mode":
            parser.add_argument("mode_name", metavar="NAME", help="flight mode, e.g. HOLD or AUTO.LOITER")
        add_link_options(parser)
        parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of every action command."""
    from groundnav.protocol import command as cmd

    request = None
    if args.command == "mode":
        try:
            request = cmd.set_mode(args.mode_name)
        except ValueError as exc:
            raise CommandFailed(str(exc)) from None
    if args.command == "takeoff" and args.alt is not None and not (math.isfinite(args.alt) and args.alt > 0):
        raise CommandFailed(f"--alt must be a positive number of metres, got {args.alt}")
    with connect(args, log_name=args.command) as (station, sysid):
        if args.command == "takeoff":
            request = cmd.takeoff(None if args.alt is None else _home_amsl_m(station, sysid) + args.alt)
        elif request is None:
            request = {
                "arm": cmd.arm,
                "disarm": lambda: cmd.disarm(force=args.force),
                "land": cmd.land,
                "rtl": cmd.rtl,
                "hold": cmd.hold,
            }[args.command]()
        return send_command(station, sysid, request)


def send_command(station: Station, sysid: int, request: CommandRequest) -> int:
    """Deliver one request to the vehicle, report the outcome, return the exit code."""
    from groundnav.protocol.command import CommandSender

    cfg = station.config.command
    sender = CommandSender(
        request,
        target_system=sysid,
        source_system=station.config.link.source_system,
        ack_timeout_s=cfg.ack_timeout_s,
        retries=cfg.retries,
        in_progress_timeout_s=cfg.in_progress_timeout_s,
        on_progress=progress,
    )
    progress(f"sending {request.description}...")
    limit_s = cfg.ack_timeout_s * (cfg.retries + 2) + cfg.in_progress_timeout_s * 10
    sent_s = station.link.now_s()
    result = station.run(sender, timeout_s=limit_s)
    print(result.describe())
    if not result.ok:
        # The reason follows the ACK as a STATUSTEXT; show that one, not older ones.
        snap = station.wait_for(sysid, lambda s: any(t.t_s >= sent_s for t in s.statustexts), _REASON_WAIT_S)
        for text in snap.statustexts if snap is not None else ():
            if text.t_s >= sent_s:
                progress(f"vehicle says [{text.severity_name}] {text.text}")
    return EXIT_OK if result.ok else EXIT_FAILED


def _home_amsl_m(station: Station, sysid: int) -> float:
    """Home altitude AMSL from HOME_POSITION, else GLOBAL_POSITION_INT alt - relative_alt."""
    snap = station.wait_for(
        sysid, lambda s: s.home_alt_amsl_m is not None or s.alt_amsl_m is not None, _POSITION_WAIT_S
    )
    if snap is None:
        raise CommandFailed(f"no HOME_POSITION or GLOBAL_POSITION_INT within {_POSITION_WAIT_S:.0f} s: "
                            "cannot turn --alt into an altitude; omit --alt to use the vehicle's default")
    if snap.home_alt_amsl_m is not None:
        return snap.home_alt_amsl_m
    return snap.alt_amsl_m - snap.alt_rel_m
