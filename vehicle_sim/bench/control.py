"""`vehicle-sim bench` provider: closed-loop speed (simulated seconds per wall second).

Two cases, each timed after its start-up (world and filter construction,
compilation, alignment, takeoff) so only steady flight counts: the hover at 5 m
and the paper's waypoint loop; ``_cpu`` is the same per thread-CPU second, the
figure comparable on a loaded machine. ``control_us_per_tick`` is the flight
computer's own share per 4 ms tick (control, guidance, autopilot) with a
stub estimator, so the controllers' cost shows apart from the filter's.
"""

from __future__ import annotations

import gc
import time

import numpy as np

from vehicle_sim.autopilot.flight_computer import FlightComputer
from vehicle_sim.autopilot.mission import paper_loop
from vehicle_sim.autopilot.status import FlightMode
from vehicle_sim.geodesy import Home
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.samples import ImuSample
from vehicle_sim.simulate import Simulation

HOVER_TIMED_S = 10.0
LOOP_TIMED_S = 10.0


def _timed(sim: Simulation, seconds: float) -> tuple[float, float]:
    """(wall-clock, thread-CPU) real-time factors of `seconds` more simulation.

    Starts from a collected heap with everything alive frozen out of the
    collector, so the window pays only for its own garbage, not for scanning
    what ran before it in the process (other providers' recordings).
    """
    gc.collect()
    gc.freeze()
    try:
        t0, c0 = time.perf_counter(), time.thread_time()
        sim.run_until(sim.t_s + seconds)
        return seconds / (time.perf_counter() - t0), seconds / (time.thread_time() - c0)
    finally:
        gc.unfreeze()


def hover_realtime_factor() -> tuple[float, float]:
    """Real-time factors (wall, CPU) of a steady hover (after takeoff)."""
    sim = Simulation()
    ap = sim.autopilot
    while not ap.arm().accepted:
        sim.run_until(sim.t_s + 0.5)
    ap.takeoff()
    while ap.mode != FlightMode.HOLD:
        sim.run_until(sim.t_s + 0.5)
    return _timed(sim, HOVER_TIMED_S)


def loop_realtime_factor() -> tuple[float, float]:
    """Real-time factors (wall, CPU) on the paper's 30 m square (timed from the first leg)."""
    home = Home()
    sim = Simulation(mission=paper_loop(home.lat_deg, home.lon_deg))
    ap = sim.autopilot
    while not ap.start_mission().accepted:
        sim.run_until(sim.t_s + 0.5)
    while not ap.in_air or ap.status().last_reached_seq < 0:
        sim.run_until(sim.t_s + 0.5)
    return _timed(sim, LOOP_TIMED_S)


class _StubEstimator:
    fault_flags = 0

    def __init__(self) -> None:
        ro = np.zeros(3)
        self._nav = NavSolution(
            0.0, np.array([0.0, 0.0, -5.0]), ro, np.array([1.0, 0, 0, 0]), ro, ro, 0.1, 0.1,
            True, True, True, True, 32.0, 118.0, 20.0,
        )

    def handle(self, sample: object) -> None:
        """Ignored."""

    def solution(self) -> NavSolution:
        return self._nav


def control_us_per_tick(n_ticks: int = 5000) -> float:
    """Flight-computer cost per IMU tick without the estimator, microseconds."""
    fc = FlightComputer(estimator=_StubEstimator())
    ap = fc.autopilot
    imus = [
        ImuSample(0.004 * (i + 1), 0.004, np.zeros(3), np.array([0.0, 0.0, -9.8]))
        for i in range(n_ticks + 500)
    ]
    for s in imus[:250]:
        fc.handle(s)
    ap.arm(force=True)  # the stub has no GPS: skip the checks
    ap.takeoff()  # climbs for ever: the stub never moves, so every loop keeps running
    for s in imus[250:500]:  # untimed: the flying loops compile on their first tick
        fc.handle(s)
    t0 = time.perf_counter()
    for s in imus[500:]:
        fc.handle(s)
    return (time.perf_counter() - t0) / n_ticks * 1e6


def measure() -> dict[str, float | dict[str, float]]:
    """One repeat of the closed-loop figures."""
    (hover, hover_cpu), (loop, loop_cpu) = hover_realtime_factor(), loop_realtime_factor()
    return {
        "closed_loop_realtime_factor": min(hover, loop),
        "closed_loop_realtime_factor_by_case": {"hover": hover, "loop": loop},
        "closed_loop_realtime_factor_cpu": min(hover_cpu, loop_cpu),
        "control_us_per_tick": control_us_per_tick(),
    }
