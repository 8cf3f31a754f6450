"""`groundnav bench [--json PATH]`: the ground station's speed figures, medians over interleaved repeats.

One module here per part measured (`telemetry`, `mission`, `link`, `ui`); the
harness (`bench_harness`: interleaved rounds, the reference workload, medians and
spreads) is shared with `vehicle-sim bench`, which groundnav never imports. No
product module imports a bench.

Key figures: ``telemetry_ingest_msgs_per_s`` (parse + telemetry update of a
realistic PX4 stream mix on one core; target >= 20,000), ``mission_upload_500_s``
(the transfer machines over raw loopback UDP; target < 1 s) and
``link_mission_upload_500_s`` (the same upload through the full link, station and
telemetry path the CLI uses, against a vehicle thread streaming telemetry) and
``link_ingest_msgs_per_s`` (datagrams over loopback UDP into the link's receive
thread and the telemetry store, wall clock) and ``ui_idle_cpu_fraction`` (the TUI
on a vehicle idling on the ground, fraction of one core; target < 0.05).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import bench_harness

#: (component, "module:function") in the order they run within a round.
PROVIDERS: list[tuple[str, str]] = [
    ("telemetry", "groundnav.bench.telemetry:measure_telemetry_ingest"),
    ("mission", "groundnav.bench.mission:measure"),
    ("link", "groundnav.bench.link:measure_link_mission_upload"),
    ("link", "groundnav.bench.link:measure_link_ingest"),
    ("ui", "groundnav.bench.ui:measure_ui_responsiveness"),
    ("ui", "groundnav.bench.ui:measure_ui_idle"),
]


def run_bench(repeats: int, progress: Callable[[str], None] | None = None) -> dict:
    """`PROVIDERS` over `repeats` interleaved rounds: medians, ``"spread"`` and ``"repeats"``."""
    return bench_harness.run_bench(PROVIDERS, repeats, progress)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bench``."""
    parser = subparsers.add_parser("bench", help="measure the ground station's speed figures",
                                   description="Run the ground-station benchmarks; medians over repeats.")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON to PATH")
    parser.add_argument("--repeats", type=int, default=5, metavar="N", help="repeats per provider (default 5)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``groundnav bench``."""
    from groundnav.commands.common import CommandFailed
    from groundnav.formats.files import write_text_atomic

    if args.repeats < 1:
        raise CommandFailed(f"--repeats must be >= 1, got {args.repeats}")
    figures = run_bench(args.repeats, progress=lambda line: print(line, file=sys.stderr, flush=True))
    for key, value in figures.items():
        if isinstance(value, float):
            print(f"{key:34s} {value:12.4g}")
    if args.json is not None:
        try:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(args.json, json.dumps(figures, indent=2) + "\n")
        except OSError as exc:
            raise CommandFailed(f"cannot write {args.json}: {exc}") from None
    return 0
