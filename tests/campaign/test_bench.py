"""bench --long adds the campaign figures, measured once after the rounds; the default run does not."""

from __future__ import annotations

from vehicle_sim import bench

calls = {"fast": 0, "slow": 0}


def fast() -> dict:
    calls["fast"] += 1
    return {"fast_figure": 1.0}


def slow() -> dict:
    calls["slow"] += 1
    return {"campaign_runs_per_cpu_hour": 100.0, "campaign_speedup_2_workers": 1.9}


def test_long_only_providers_run_once_and_only_with_long(monkeypatch):
    monkeypatch.setattr(bench, "PROVIDERS", [("fast", f"{__name__}:fast")])
    monkeypatch.setattr(bench, "LONG_PROVIDERS", [("campaign", f"{__name__}:slow")])
    short = bench.run_bench(2)
    assert "campaign_speedup_2_workers" not in short and calls == {"fast": 2, "slow": 0}
    full = bench.run_bench(3, once=True)
    assert calls == {"fast": 5, "slow": 1}
    assert full["campaign_runs_per_cpu_hour"] == 100.0 and full["campaign_speedup_2_workers"] == 1.9
    assert full["spread"]["campaign_speedup_2_workers"] == 0.0
    assert "campaign_speedup_2_workers" in bench.format_table(full)


def test_the_shipped_long_provider_is_the_campaign_bench():
    assert ("campaign", "vehicle_sim.bench.campaign:measure") in bench.LONG_PROVIDERS
    assert all(name != "campaign" for name, _ in bench.PROVIDERS)
