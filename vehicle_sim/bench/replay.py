"""Bench provider for `vehicle-sim bench`: how fast a real log replays.

``replay_realtime_factor``: seconds of log per wall second for the whole
`vehicle-sim replay` pipeline with the SR-CDKF (read the PX4 SITL fixture log,
run the filter, compare with EKF2), CSV and plots excluded.
``replay_estimator_realtime_factor``: the same for the time spent inside the
estimator only. ``replay_30min_log_s``: the projected wall time for a
30-minute log at the measured rate (target: under 60 s).
"""

from __future__ import annotations

import time
from pathlib import Path

#: The log replayed: the public PX4 SITL fixture kept with the tests.
BENCH_LOG = Path(__file__).resolve().parents[2] / "tests" / "data" / "px4_sitl_takeoff_land.ulg"
_THIRTY_MINUTES_S = 1800.0


def measure() -> dict[str, float]:
    """One repeat: read, replay and compare the fixture log once."""
    from vehicle_sim.replay.formats import read_log
    from vehicle_sim.replay.metrics import compare
    from vehicle_sim.replay.run import replay

    if not BENCH_LOG.is_file():
        raise FileNotFoundError(f"replay bench needs the fixture log {BENCH_LOG} (run from the repository)")
    start = time.perf_counter()
    log = read_log(BENCH_LOG)
    result = replay(log, "srcdkf")
    compare(result, log.onboard)
    wall = time.perf_counter() - start
    factor = result.duration_s / wall
    return {
        "replay_realtime_factor": factor,
        "replay_estimator_realtime_factor": result.duration_s / result.wall_s,
        "replay_30min_log_s": _THIRTY_MINUTES_S / factor,
    }
