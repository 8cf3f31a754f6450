"""`vehicle-sim fly`: a short headless flight of the world with the truth-fed scripted flyer.

Spool up, take off to 5 m, fly a small square, land; print one line a second
(time, phase, position, height, speed, battery, sensor sample counts) and a
summary. This is what `make demo` runs until the ground station exists.
"""

from __future__ import annotations

import argparse
import time


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim fly`."""
    p = sub.add_parser("fly", help="a short headless scripted flight of the simulated world")
    p.add_argument("--seed", type=int, default=1, help="random seed of the world (default 1)")
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds at most (default 20)")
    p.set_defaults(func=lambda args: main(args.seed, args.duration))


def main(seed: int, duration_s: float) -> int:
    """Fly, print, and return the exit code (0 when the vehicle landed or the time ran out)."""
    import math
    from collections import Counter

    from vehicle_sim.world.scripted import FlightPlan, fly_scripted
    from vehicle_sim.world.world import World

    if not duration_s > 0.0 or not math.isfinite(duration_s):
        print(f"fly: --duration must be a positive number of seconds, got {duration_s}")
        return 2
    wall0 = time.perf_counter()
    world = World(seed=seed)
    plan = FlightPlan(
        setpoints=FlightPlan.square(side_m=2.0, alt_m=5.0, hold_s=0.5).setpoints,
        takeoff_alt_m=5.0,
        climb_mps=1.5,
        land_mps=0.75,
        cruise_mps=2.0,
    )
    home = world.home
    field = world.magnetic_field
    print(
        f"vehicle-sim fly: seed {seed}, home {home.lat_deg:.4f} N {home.lon_deg:.4f} E {home.alt_amsl_m:.0f} m, "
        f"field {field.intensity_gauss:.3f} G, dec {field.declination_deg:+.2f} deg, inc {field.inclination_deg:+.2f} deg"
    )
    print(f"{'t_s':>6} {'phase':9} {'north':>6} {'east':>6} {'height':>6} {'speed':>5} {'batt_V':>6}  samples")
    counts: Counter[str] = Counter()
    state = {"next_print_s": 0.0, "max_height_m": 0.0, "phase": "", "airborne_speed": 0.0}
    names = {
        "ImuSample": "imu",
        "MagSample": "mag",
        "GpsSample": "gps",
        "BaroSample": "baro",
        "FlowSample": "flow",
        "RangeSample": "range",
    }

    def line(truth, phase: str) -> None:
        speed = math.sqrt(float(truth.vel_ned_mps @ truth.vel_ned_mps))
        c = " ".join(f"{names[k]} {counts[k]}" for k in names)
        print(
            f"{truth.t_s:6.2f} {phase:9} {truth.pos_ned_m[0]:6.2f} {truth.pos_ned_m[1]:6.2f} "
            f"{truth.height_agl_m:6.2f} {speed:5.2f} {truth.battery_voltage_v:6.2f}  {c}"
        )

    def on_tick(truth, new, phase: str) -> None:
        for s in new:
            counts[type(s).__name__] += 1
        state["max_height_m"] = max(state["max_height_m"], truth.height_agl_m)
        if not truth.on_ground:
            state["airborne_speed"] = float(truth.vel_ned_mps[2])
        if truth.t_s + 1e-9 >= state["next_print_s"] or phase != state["phase"]:
            line(truth, phase)
            state["next_print_s"] = math.floor(truth.t_s + 1e-9) + 1.0
            state["phase"] = phase

    fly_scripted(world, plan, duration_s, on_tick=on_tick, keep=False)
    truth = world.truth
    if state["next_print_s"] <= truth.t_s:
        line(truth, state["phase"])
    wall = time.perf_counter() - wall0
    landed = state["phase"] == "landed"
    outcome = (
        f"landed at {truth.t_s:.2f} s, {math.hypot(*truth.pos_ned_m[:2]):.2f} m from the start, "
        f"touchdown at {state['airborne_speed']:.2f} m/s"
        if landed
        else f"time ran out in phase {state['phase']} at height {truth.height_agl_m:.2f} m"
    )
    print(f"{outcome}; max height {state['max_height_m']:.2f} m; battery {truth.battery_remaining:.1%} left")
    rates = ", ".join(f"{names[k]} {counts[k] / truth.t_s:.0f} Hz" for k in names) if truth.t_s > 0 else ""
    print(f"sensor rates: {rates}")
    print(f"{truth.t_s:.1f} simulated s in {wall:.2f} wall s (start-up and numba compile/cache load included)")
    return 0
