"""The campaign's speed figures (``vehicle-sim bench --long`` only: a few minutes of flying).

``campaign_runs_per_cpu_hour``: loop-campaign runs (both filters each) per hour
of worker CPU time on a 2-worker LocalCluster (the workers' own process CPU, so
a loaded machine, which gives them less than a core each, does not lower it).

``campaign_speedup_2_workers``: the wall time of `RUNS` equal flights on one
worker over that on two (the issue's target: >= 1.8 on 2 otherwise idle cores).
The flights are the loop campaign's cut to `SPEEDUP_FLIGHT_S` (all still in the
air then), so every task is the same length and two workers split them evenly;
whole loop runs are not (run 0 flies 160 s, runs 1-3 land at ~80 s: 1.67x at best
on 4 runs). Every worker flies a smoke run untimed first (`Client.run`: each
worker, not wherever the scheduler puts a task), so no warm-up is timed.
``campaign_worker_cpu_share_2_workers``: the two workers' CPU time over 2x that
wall time: ~1 when each had a core; well below, the machine was busy and a low
speedup is the host's, not the engine's.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from vehicle_sim.campaign import engine, spec, task

#: Runs per timed campaign: two per worker.
RUNS = 4
#: Simulated seconds of each speedup flight (the loop's runs land at ~80 s).
SPEEDUP_FLIGHT_S = 60.0


def _equal_flights(loop: spec.Campaign) -> spec.Campaign:
    return dataclasses.replace(loop, name=f"{loop.name}-{SPEEDUP_FLIGHT_S:.0f}s", digest=f"{loop.digest}-cut",
                               scenario=loop.scenario.shortened(SPEEDUP_FLIGHT_S))  # fmt: skip


def _timed(client: object, campaign: spec.Campaign, out: Path) -> tuple[float, float]:
    """(wall s, the workers' CPU s) of `RUNS` runs of `campaign`."""
    cpu0 = sum(client.run(time.process_time).values())
    t0 = time.perf_counter()
    engine.run_campaign(campaign, RUNS, out, scheduler=client.scheduler.address, plots_wanted=False)
    wall = time.perf_counter() - t0
    return wall, sum(client.run(time.process_time).values()) - cpu0


def measure() -> dict[str, float]:
    """Loop runs on two workers (CPU cost), then `RUNS` equal flights on two workers and on one (speedup)."""
    from distributed import Client

    loop, smoke = spec.load("loop"), spec.load("smoke")
    equal = _equal_flights(loop)
    walls, cpus = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (2, 1):
            with engine.local_cluster(workers) as cluster, Client(cluster) as client:
                client.run(task.fly, smoke.run_spec(0))  # on every worker: kernels loaded, untimed
                if workers == 2:
                    _, loop_cpu_s = _timed(client, loop, Path(tmp) / "loop")
                walls[workers], cpus[workers] = _timed(client, equal, Path(tmp) / f"equal{workers}")
    return {
        "campaign_runs_per_cpu_hour": RUNS / (loop_cpu_s / 3600.0),
        "campaign_speedup_2_workers": walls[1] / walls[2],
        "campaign_worker_cpu_share_2_workers": cpus[2] / (2 * walls[2]),
    }
