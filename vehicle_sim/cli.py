"""`vehicle-sim`: fly, run, evaluate and benchmark the simulated vehicle.

Each subcommand lives in its own module exposing ``add_parser(subparsers)``
(which sets ``func`` via ``set_defaults``) and keeps heavy imports inside the
handler, so ``--help`` stays instant.
"""

from __future__ import annotations

import argparse
import importlib

from vehicle_sim import __version__

#: Modules providing one subcommand each, in the order ``--help`` lists them.
COMMAND_MODULES: list[str] = [
    "vehicle_sim.fly",
    "vehicle_sim.run",
    "vehicle_sim.bench",
    "vehicle_sim.replay.command",
    "vehicle_sim.evaluation.command",
    "vehicle_sim.campaign.command",
    "vehicle_sim.companion.command",
]


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one subparser per command module."""
    parser = argparse.ArgumentParser(
        prog="vehicle-sim",
        description="The simulated quadrotor and its SR-CDKF flight computer.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    add_version(parser, f"vehicle-sim {__version__}")
    return parser


def add_version(parser: argparse.ArgumentParser, text: str) -> None:
    """``--version`` on ``parser`` and every subcommand under it (``vehicle-sim eval --version`` too)."""
    parser.add_argument("--version", action="version", version=text)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                add_version(child, text)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and dispatch; returns the process exit code."""
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)
