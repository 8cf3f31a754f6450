"""`vehicle-sim bench`: the vehicle-side speed figures, as medians over interleaved repeats.

The machine is shared and noisy, so every provider is run once per round, rounds
interleave the providers, and a fixed reference workload is timed in each round
too: figures from different runs can be compared through their ratio to it.

A provider is a function ``measure() -> dict`` returning one repeat's figures
(floats, or one level of nested dicts of floats); the runner takes the median
and the spread of each key. Each component registers its provider in
`PROVIDERS` when it lands.
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import time
from collections.abc import Callable
import numpy as np

from vehicle_sim.files import write_text_atomic

Figures = dict[str, float | dict[str, float]]

#: (component, "module:function") in the order they run within a round.
PROVIDERS: list[tuple[str, str]] = [
    ("world", "vehicle_sim.world.bench:measure"),
    ("replay", "vehicle_sim.replay.bench:measure"),
    ("nav", "vehicle_sim.nav.bench:measure"),
    ("control", "vehicle_sim.control.bench:measure"),
    ("mavlink", "vehicle_sim.mavlink.bench:measure"),
    ("companion", "vehicle_sim.companion.bench:measure"),
]
#: Providers too slow to repeat (minutes each): measured once, after the rounds, with --long only.
LONG_PROVIDERS: list[tuple[str, str]] = [
    ("campaign", "vehicle_sim.campaign.bench:measure"),
]


def reference_workload_us() -> float:
    """Time a fixed mix of interpreter and small-numpy work, microseconds per iteration."""
    a = np.arange(9.0).reshape(3, 3)
    v = np.ones(3)
    n = 5000
    t0 = time.perf_counter()
    acc = 0.0
    for i in range(n):
        w = a @ v
        acc += float(w[0]) * 1e-9 + i * 1e-12
    return (time.perf_counter() - t0) / n * 1e6


def _load(spec: str) -> Callable[[], Figures]:
    module_name, func_name = spec.split(":")
    return getattr(importlib.import_module(module_name), func_name)


def _flatten(fig: Figures) -> dict[tuple[str, ...], float]:
    flat: dict[tuple[str, ...], float] = {}
    for key, value in fig.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[(key, sub)] = float(v)
        else:
            flat[(key,)] = float(value)
    return flat


def _nest(flat: dict[tuple[str, ...], float]) -> Figures:
    out: Figures = {}
    for key, value in flat.items():
        if len(key) == 1:
            out[key[0]] = value
        else:
            out.setdefault(key[0], {})[key[1]] = value  # type: ignore[union-attr]
    return out


def run_bench(repeats: int, progress: Callable[[str], None] | None = None, once: bool = False) -> dict:
    """Run every provider `repeats` times, interleaved, and summarise.

    Args:
        repeats: rounds of `PROVIDERS`.
        progress: called with a line per provider call.
        once: also measure each of `LONG_PROVIDERS` once after the rounds (spread 0).

    Returns:
        The medians at top level (the documented keys), plus ``"spread"``
        (max - min of each key over the repeats, same shape) and ``"repeats"``.
    """
    providers = [(name, _load(spec)) for name, spec in PROVIDERS]
    samples: dict[tuple[str, ...], list[float]] = {}
    for r in range(repeats):
        samples.setdefault(("reference_workload_us",), []).append(reference_workload_us())
        for name, measure in providers:
            if progress:
                progress(f"round {r + 1}/{repeats}: {name}")
            for key, value in _flatten(measure()).items():
                samples.setdefault(key, []).append(value)
    for name, spec in LONG_PROVIDERS if once else ():
        if progress:
            progress(f"once: {name}")
        for key, value in _flatten(_load(spec)()).items():
            samples[key] = [value]
    medians = {k: statistics.median(v) for k, v in samples.items()}
    spread = {k: max(v) - min(v) for k, v in samples.items()}
    result = _nest(medians)
    result["spread"] = _nest(spread)
    result["repeats"] = repeats
    return result


def format_table(result: dict) -> str:
    """Render the medians and spreads as an aligned two-column table."""
    flat = _flatten({k: v for k, v in result.items() if k not in ("spread", "repeats")})
    spread = _flatten(result["spread"])
    width = max(len(".".join(k)) for k in flat)
    lines = [f"{'figure'.ljust(width)}  {'median':>12}  {'spread':>10}"]
    for key, value in flat.items():
        lines.append(f"{'.'.join(key).ljust(width)}  {value:12.3f}  {spread[key]:10.3f}")
    lines.append(f"({result['repeats']} interleaved repeats)")
    return "\n".join(lines)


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
