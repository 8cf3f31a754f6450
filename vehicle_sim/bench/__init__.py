"""`vehicle-sim bench`: the vehicle-side speed figures, as medians over interleaved repeats.

One module per product package measures it (`vehicle_sim.bench.world`, `.nav`, ...);
the harness (`bench_harness`: interleaved rounds, the reference workload, medians
and spreads) is shared with `groundnav bench`. No product module imports a bench.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

import bench_harness
from vehicle_sim.files import write_text_atomic

#: (component, "module:function") in the order they run within a round.
PROVIDERS: list[tuple[str, str]] = [
    ("world", "vehicle_sim.bench.world:measure"),
    ("replay", "vehicle_sim.bench.replay:measure"),
    ("nav", "vehicle_sim.bench.nav:measure"),
    ("control", "vehicle_sim.bench.control:measure"),
    ("mavlink", "vehicle_sim.bench.mavlink:measure"),
    ("companion", "vehicle_sim.bench.companion:measure"),
]
#: Providers too slow to repeat (minutes each): measured once, after the rounds, with --long only.
LONG_PROVIDERS: list[tuple[str, str]] = [
    ("campaign", "vehicle_sim.bench.campaign:measure"),
]

format_table = bench_harness.format_table


def run_bench(repeats: int, progress: Callable[[str], None] | None = None, once: bool = False) -> dict:
    """`PROVIDERS` over `repeats` interleaved rounds (and `LONG_PROVIDERS` once if `once`)."""
    return bench_harness.run_bench(PROVIDERS, repeats, progress, LONG_PROVIDERS if once else ())


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim bench`."""
    p = sub.add_parser("bench", help="speed figures: medians over interleaved repeats")
    p.add_argument("--json", metavar="PATH", help="also write the figures as JSON to PATH")
    p.add_argument("--long", action="store_true",
                   help="more repeats (slower, tighter), and the campaign figures (minutes of flying)")
    p.set_defaults(func=lambda args: main(args.json, args.long))


def main(json_path: str | None, long: bool) -> int:
    """Entry point of `vehicle-sim bench`."""
    repeats = 15 if long else 3

    def progress(msg: str) -> None:
        print(f"bench: {msg}", file=sys.stderr, flush=True)

    result = run_bench(repeats, progress, once=long)
    print(format_table(result))
    if json_path:
        write_text_atomic(json_path, json.dumps(result, indent=2) + "\n")
    return 0
