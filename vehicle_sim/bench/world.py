"""Bench provider for `vehicle-sim bench`: the world's real-time factor.

``world_realtime_factor``: simulated seconds per wall second of the world alone
(1 kHz physics, Dryden turbulence, every sensor, samples built), driven the way
the closed loop drives it: one `World.advance` per 4 ms control tick with the
command held, hovering at 5 m. World construction and numba compilation (or
cache load) happen before the clock starts.

``world_realtime_factor_best_window``: the same, over the fastest 0.4 s window of
the run, a figure less sensitive to other load on a shared machine.

``world_realtime_factor_cpu``: simulated seconds per second of this thread's CPU
time over the whole run: what the world costs, whatever else the machine runs
(on an idle machine it approaches ``world_realtime_factor``).

``world_realtime_factor_realistic``: ``world_realtime_factor`` on the realistic
world profile (vibration at the physics rate, the magnetometer residual).
"""

from __future__ import annotations

import gc
import time

#: Simulated seconds timed per repeat.
BENCH_SIM_S = 10.0
CONTROL_PERIOD_S = 0.004
#: Control ticks per timing window (0.4 s).
WINDOW_TICKS = 100


def measure() -> dict[str, float]:
    """One repeat: build and warm a world, then time BENCH_SIM_S of hover, on each profile."""
    paper = _time_hover("paper")
    realistic = _time_hover("realistic")
    return {**paper, "world_realtime_factor_realistic": realistic["world_realtime_factor"]}


def _time_hover(profile: str) -> dict[str, float]:
    from vehicle_sim.scenario import Scenario
    from vehicle_sim.world.wind import WindConfig
    from vehicle_sim.world.world import InitialState, World

    scenario = Scenario(name="bench", wind=WindConfig(mean_speed_mps=2.0, turbulence="dryden")).with_profile(profile)
    probe = World(seed=0)
    hover = probe.airframe.hover_omega_rad_s
    world = World(
        seed=0,
        scenario=scenario,
        initial=InitialState(pos_ned_m=(0.0, 0.0, -5.0), rotor_rad_s=(hover,) * 4),
    )
    cmd = [hover] * 4
    world.advance(CONTROL_PERIOD_S, cmd)
    n_windows = int(round(BENCH_SIM_S / (CONTROL_PERIOD_S * WINDOW_TICKS)))
    t0 = world.t_s
    tick = 0
    walls = []
    gc.collect()  # a collected heap: no charge for what ran before in the process
    cpu_start = time.thread_time()
    for _ in range(n_windows):
        start = time.perf_counter()
        for _ in range(WINDOW_TICKS):
            tick += 1
            world.advance(t0 + tick * CONTROL_PERIOD_S, cmd)
        walls.append(time.perf_counter() - start)
    cpu_s = time.thread_time() - cpu_start
    window_s = WINDOW_TICKS * CONTROL_PERIOD_S
    return {
        "world_realtime_factor": n_windows * window_s / sum(walls),
        "world_realtime_factor_best_window": window_s / min(walls),
        "world_realtime_factor_cpu": n_windows * window_s / cpu_s,
    }
