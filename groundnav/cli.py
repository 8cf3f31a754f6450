"""`groundnav`: the ground station's command line.

Each subcommand lives in its own module exposing ``add_parser(subparsers)``
(which sets ``func`` via ``set_defaults``) and keeps heavy imports inside the
handler, so ``--help`` stays instant. ``groundnav`` with no subcommand runs
`DEFAULT_COMMAND` (the TUI) once a module registers it.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from groundnav import __version__

#: Modules providing one or more subcommands each, in the order ``--help`` lists them.
COMMAND_MODULES: list[str] = [
    "groundnav.commands.status",
    "groundnav.commands.action",
    "groundnav.commands.mission",
    "groundnav.commands.param",
    "groundnav.commands.signing",
    "groundnav.bench",
    "groundnav.ui.cli",
    "groundnav.demo",
]

#: The subcommand run when none is given.
DEFAULT_COMMAND = "ui"


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one subparser per command."""
    parser = argparse.ArgumentParser(
        prog="groundnav",
        description="A terminal MAVLink ground station: status, commands, missions, telemetry logs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    _add_version(parser, f"groundnav {__version__}")
    return parser


def _add_version(parser: argparse.ArgumentParser, text: str) -> None:
    """``--version`` on ``parser`` and every subcommand under it (``groundnav mission upload --version`` too).

    vehicle_sim/cli.py has the same few lines: the two packages never import each other.
    """
    parser.add_argument("--version", action="version", version=text)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _add_version(child, text)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and dispatch; returns the process exit code (0 only on success)."""
    from groundnav.commands.common import EXIT_FAILED, CommandFailed

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    subcommands = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    if not argv and DEFAULT_COMMAND in subcommands:
        argv = [DEFAULT_COMMAND]
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except (CommandFailed, TimeoutError) as exc:
        print(f"groundnav {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"groundnav {args.command}: interrupted", file=sys.stderr)
        return 130
