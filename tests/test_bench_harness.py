"""The shared bench harness: interleaved rounds, medians and spreads; every registered provider resolves."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import bench_harness
import groundnav.bench
import vehicle_sim.bench

calls: list[str] = []
_values = iter([3.0, 1.0, 2.0])


def first() -> dict:
    calls.append("first")
    return {"x": next(_values), "nested": {"a": 1.0}}


def second() -> dict:
    calls.append("second")
    return {"y": 5.0}


def test_rounds_interleave_and_report_median_spread_and_the_reference():
    providers = [("first", f"{__name__}:first"), ("second", f"{__name__}:second")]
    result = bench_harness.run_bench(providers, 3)
    assert calls == ["first", "second"] * 3
    assert result["x"] == 2.0 and result["spread"]["x"] == 2.0
    assert result["nested"] == {"a": 1.0} and result["y"] == 5.0 and result["repeats"] == 3
    assert result["reference_workload_us"] > 0.0
    assert "nested.a" in bench_harness.format_table(result)


def test_every_registered_provider_of_both_benches_resolves():
    """Each "module:function" names a function of a bench module (read, not imported: imports compile kernels)."""
    specs = groundnav.bench.PROVIDERS + vehicle_sim.bench.PROVIDERS + vehicle_sim.bench.LONG_PROVIDERS
    for _, spec in specs:
        module, func = spec.split(":")
        found = importlib.util.find_spec(module)
        assert found is not None and found.origin, spec
        tree = ast.parse(Path(found.origin).read_text(encoding="utf-8"))
        assert func in {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}, spec
    assert all(spec.split(":")[0].startswith(("groundnav.bench.", "vehicle_sim.bench.")) for _, spec in specs)
