"""`vehicle-sim`: fly, run, evaluate and benchmark the simulated vehicle."""

from __future__ import annotations

import argparse


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vehicle-sim",
        description="The simulated quadrotor and its SR-CDKF flight computer.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    fly = sub.add_parser("fly", help="fly a short headless demo flight and print what happened")
    fly.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    fly.add_argument("--duration", type=float, default=20.0, help="simulated seconds (default 20)")

    bench = sub.add_parser("bench", help="speed figures: medians over interleaved repeats")
    bench.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    bench.add_argument("--long", action="store_true", help="more repeats (slower, tighter)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and dispatch; returns the process exit code."""
    args = _build_parser().parse_args(argv)
    if args.command == "bench":
        from vehicle_sim.bench import main as bench_main

        return bench_main(args.json, args.long)
    if args.command == "fly":
        from vehicle_sim.fly import main as fly_main

        return fly_main(seed=args.seed, duration_s=args.duration)
    raise AssertionError(args.command)
