"""Options and plumbing every `groundnav` command that talks to a vehicle shares.

`add_link_options` gives a subparser ``--connect``, ``--sysid``, ``--wait``,
``--log-dir``, ``--no-log``, ``--config`` and ``--signing-key``; `connect` turns the parsed
arguments into an open `Station` and the vehicle's system id, printing progress
on stderr so stdout stays clean for results and ``--json``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from groundnav.config import Config, ConfigError, LinkConfig, load_config, with_overrides

from groundnav.link.monitor import LinkEvent, LinkEventKind

if TYPE_CHECKING:
    from groundnav.station import Station

EXIT_OK = 0
EXIT_FAILED = 1


class CommandFailed(Exception):
    """A command could not do what was asked; the message is shown to the user (exit code 1)."""


def add_link_options(parser: argparse.ArgumentParser) -> None:
    """Add the connection and logging options to a subcommand's parser."""
    group = parser.add_argument_group("connection")
    group.add_argument(
        "--connect",
        metavar="URL",
        help=f"pymavlink URL: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
        f"or a serial DEVICE[,BAUD] (default {LinkConfig.url})",
    )
    group.add_argument("--sysid", type=int, metavar="N", help="vehicle system id (default: the first heard)")
    group.add_argument("--wait", type=float, metavar="S", help="seconds to wait for the vehicle (default 10)")
    group.add_argument("--config", type=Path, metavar="FILE", help="TOML configuration file")
    group.add_argument("--signing-key", type=Path, metavar="FILE",
                       help="sign the link (MAVLink 2): FILE's first line is the passphrase, the key its "
                            "SHA-256 as MAVProxy's 'signing setup'; FILE must be chmod 600")
    logs = parser.add_argument_group("telemetry log")
    logs.add_argument("--log-dir", type=Path, metavar="DIR",
                      help="where to write YYYYmmdd-HHMMSS-<command>.tlog (default ./logs)")
    logs.add_argument("--no-log", action="store_true", help="do not record a .tlog")


def config_from_args(args: argparse.Namespace) -> Config:
    """The configuration file (if any) with the command-line overrides applied.

    Raises:
        CommandFailed: invalid configuration.
    """
    try:
        config = load_config(args.config)
        link: dict = {}
        log: dict = {}
        command: dict = {}
        if args.connect:
            link["url"] = args.connect
        if getattr(args, "signing_key", None) is not None:
            link["signing_key"] = str(args.signing_key)
        if args.log_dir is not None:
            log["log_dir"] = str(args.log_dir)
        if args.no_log:
            log["enabled"] = False
        if args.wait is not None:
            command["vehicle_wait_s"] = args.wait
        return with_overrides(config, link=link, log=log, command=command)
    except ConfigError as exc:
        raise CommandFailed(str(exc)) from None


def progress(line: str) -> None:
    """Show a progress line on the terminal (stderr)."""
    print(line, file=sys.stderr, flush=True)


@contextmanager
def connect(args: argparse.Namespace, log_name: str) -> Iterator[tuple[Station, int]]:
    """Open the station and wait for the vehicle.

    Yields:
        (station, sysid).

    Raises:
        CommandFailed: link cannot be opened or no vehicle within the wait.
    """
    from groundnav.link.mavlink_io import LinkError
    from groundnav.station import Station

    config = config_from_args(args)
    try:
        station = Station.open(config, log_name=log_name)
    except (LinkError, OSError) as exc:
        raise CommandFailed(str(exc)) from None
    unsubscribe = station.link.subscribe_events(_report_link_event)
    try:
        wanted, used = config.link.source_component, station.config.link.source_component
        if used != wanted:
            progress(f"component id {wanted} is in use by another groundnav here: using {used}")
        if station.tlog_path is not None:
            progress(f"recording {station.tlog_path}")
        wait_s = config.command.vehicle_wait_s
        progress(f"waiting for vehicle on {config.link.url} ({wait_s:.0f} s)...")
        sysid = station.wait_vehicle(wait_s, args.sysid)
        if sysid is None:
            who = "a vehicle" if args.sysid is None else f"vehicle {args.sysid}"
            signing = station.link.signing
            why = ""
            if signing.rejected:
                why = f"; {signing.rejected} frames failed the signature check: is --signing-key the vehicle's key?"
            elif signing.key is not None:
                why = "; a vehicle that signs with another key neither answers nor is heard"
            raise CommandFailed(f"no heartbeat from {who} on {config.link.url} within {wait_s:.0f} s{why}")
        if not station.link.signing.may_send:
            raise CommandFailed(
                f"vehicle {sysid} signs its messages and we have no key: pass --signing-key FILE "
                "(nothing was sent to it)"
            )
        signed = "signed" if station.link.signing.key is not None and station.link.signing.signs(sysid) else "UNSIGNED"
        progress(f"connected to vehicle {sysid} ({signed})")
        yield station, sysid
    finally:
        unsubscribe()
        station.close()


def _report_link_event(event: LinkEvent) -> None:
    if event.kind is not LinkEventKind.FOUND:
        progress(event.describe())
