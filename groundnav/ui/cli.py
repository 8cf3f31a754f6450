"""`groundnav ui` (and bare `groundnav`): open the TUI on a link, or offline for planning."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `groundnav ui`."""
    from groundnav.commands.common import add_link_options

    p = sub.add_parser("ui", help="the terminal ground station (the default command)")
    add_link_options(p)
    p.add_argument("--offline", action="store_true", help="open no link: plan missions without a vehicle")
    p.add_argument("--mission", type=Path, metavar="FILE", help="open this .plan or .waypoints file in the planner")
    p.add_argument("--screen", choices=("fly", "plan", "health", "params"), default=None,
                   help="first screen (default: fly, or plan when offline)")
    p.set_defaults(func=run_ui)


def load_initial_mission(path: Path | None):
    """The mission to open at start, or None.

    Raises:
        CommandFailed: the file cannot be read (the message names the problem).
    """
    from groundnav.commands.common import CommandFailed
    from groundnav.formats.errors import read_error_text
    from groundnav.formats.mission_file import load_mission

    if path is None:
        return None
    try:
        return load_mission(path)
    except (OSError, ValueError) as exc:
        raise CommandFailed(read_error_text(path, exc)) from None


def run_ui(args: argparse.Namespace) -> int:
    """Entry point of `groundnav ui`."""
    from groundnav.commands.common import CommandFailed, config_from_args
    from groundnav.link.mavlink_io import LinkError
    from groundnav.station import Station
    from groundnav.ui.app import GroundnavApp
    from groundnav.ui.live import LiveSession

    mission = load_initial_mission(args.mission)
    session = None
    if not args.offline:
        config = config_from_args(args)
        try:
            station = Station.open(config, log_name="ui")
        except (LinkError, OSError) as exc:
            raise CommandFailed(f"{exc} (use --offline to plan without a vehicle)") from None
        session = LiveSession(station, args.sysid)
    screen = args.screen or ("plan" if args.offline else "fly")
    app = GroundnavApp(session=session, mission=mission, mission_path=args.mission, start_screen=screen)
    try:
        app.run()
    finally:
        app.session.close()
    return 0
