"""The benchmark harness both products share: medians over interleaved repeats.

The machine is shared and noisy, so every provider is run once per round, rounds
interleave the providers, and a fixed reference workload is timed in each round
too: figures from different runs can be compared through their ratio to it.

A provider is a function ``measure() -> dict`` returning one repeat's figures
(floats, or one level of nested dicts of floats), named ``"module:function"``.

Why a package of its own: `vehicle-sim bench` and `groundnav bench` run the same
harness, and the vehicle and the ground station never import each other (a ground
station that needs the simulator installed to time itself would not be one).
"""

from __future__ import annotations

import importlib
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

Figures = dict[str, float | dict[str, float]]
#: (component, "module:function").
Provider = tuple[str, str]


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


def load(spec: str) -> Callable[[], Figures]:
    """The function a ``"module:function"`` spec names."""
    module_name, func_name = spec.split(":")
    return getattr(importlib.import_module(module_name), func_name)


def flatten(fig: Figures) -> dict[tuple[str, ...], float]:
    """``{"a": 1, "b": {"c": 2}}`` -> ``{("a",): 1.0, ("b", "c"): 2.0}``."""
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


def run_bench(
    providers: Sequence[Provider],
    repeats: int,
    progress: Callable[[str], None] | None = None,
    once: Sequence[Provider] = (),
) -> dict:
    """Run every provider `repeats` times, interleaved, and summarise.

    Args:
        providers: run once per round, in this order.
        repeats: rounds of `providers`.
        progress: called with a line per provider call.
        once: providers too slow to repeat, measured once after the rounds (spread 0).

    Returns:
        The medians at top level (the documented keys, ``reference_workload_us`` among
        them), plus ``"spread"`` (max - min of each key over the repeats, same shape)
        and ``"repeats"``.
    """
    loaded = [(name, load(spec)) for name, spec in providers]
    samples: dict[tuple[str, ...], list[float]] = {}
    for r in range(repeats):
        samples.setdefault(("reference_workload_us",), []).append(reference_workload_us())
        for name, measure in loaded:
            if progress:
                progress(f"round {r + 1}/{repeats}: {name}")
            for key, value in flatten(measure()).items():
                samples.setdefault(key, []).append(value)
    for name, spec in once:
        if progress:
            progress(f"once: {name}")
        for key, value in flatten(load(spec)()).items():
            samples[key] = [value]
    medians = {k: statistics.median(v) for k, v in samples.items()}
    spread = {k: max(v) - min(v) for k, v in samples.items()}
    return {**_nest(medians), "spread": _nest(spread), "repeats": repeats}


def format_table(result: dict) -> str:
    """Render the medians and spreads as an aligned two-column table."""
    flat = flatten({k: v for k, v in result.items() if k not in ("spread", "repeats")})
    spread = flatten(result["spread"])
    width = max(len(".".join(k)) for k in flat)
    lines = [f"{'figure'.ljust(width)}  {'median':>12}  {'spread':>10}"]
    for key, value in flat.items():
        lines.append(f"{'.'.join(key).ljust(width)}  {value:12.3f}  {spread[key]:10.3f}")
    lines.append(f"({result['repeats']} interleaved repeats)")
    return "\n".join(lines)
