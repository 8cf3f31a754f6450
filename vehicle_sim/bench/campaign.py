"""The campaign's speed figures (``vehicle-sim bench --long`` only: a few minutes of flying).

``campaign_runs_per_cpu_hour``: loop-campaign runs (both filters each) per
worker-hour on a 2-worker LocalCluster, cluster start and warm-up excluded.
``campaign_speedup_2_workers``: the same runs' wall time on one worker over
that on two (the issue's target is >= 1.8 on 2 otherwise idle cores).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from vehicle_sim.campaign import engine, spec

#: Loop runs per timed campaign: even, so two workers share them evenly.
RUNS = 4


def _timed(campaign: spec.Campaign, address: str, out: Path) -> float:
    t0 = time.perf_counter()
    engine.run_campaign(campaign, RUNS, out, scheduler=address, plots_wanted=False)
    return time.perf_counter() - t0


def measure() -> dict[str, float]:
    """Fly `RUNS` loop runs on two workers, then on one, each cluster warmed by a smoke run per worker first."""
    loop, smoke = spec.load("loop"), spec.load("smoke")
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (2, 1):
            with engine.local_cluster(workers) as cluster:
                address = cluster.scheduler_address
                engine.run_campaign(smoke, workers, Path(tmp) / f"warm{workers}", scheduler=address, plots_wanted=False)
                walls[workers] = _timed(loop, address, Path(tmp) / f"loop{workers}")
    return {"campaign_runs_per_cpu_hour": RUNS / (2 * walls[2] / 3600.0),
            "campaign_speedup_2_workers": walls[1] / walls[2]}
