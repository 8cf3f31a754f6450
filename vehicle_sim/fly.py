"""`vehicle-sim fly`: a short headless flight of the real closed loop, printed as it happens.

The steppable `vehicle_sim.simulate.Simulation` (the world, and the flight
computer flying on its SR-CDKF) gets a 10 m `paper_loop` mission at 5 m; the
mission starts as soon as the arming checks pass (estimator aligned, GPS origin
set). One line per simulated second shows the mode, the estimated and the true
position (both in the world's NED frame about home), the estimation error, the
horizontal distance to the current target as the autopilot sees it, and the
autopilot's events; a summary ends the run. This is what `make demo` runs until
the ground station's demo lands.
"""

from __future__ import annotations

import argparse
import math
import time

from vehicle_sim.profile_option import add_world_profile_option

#: Loop side and height, m, and the state checks' period, s.
SIDE_M = 10.0
ALT_M = 5.0
CHECK_S = 0.1


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim fly`."""
    p = sub.add_parser("fly", help="fly a small waypoint loop in the closed-loop simulation, printed live")
    p.add_argument("--seed", type=int, default=0, help="random seed of the world (default 0, as every command)")
    p.add_argument("--duration", type=float, default=120.0, help="simulated seconds at most (default 120)")
    add_world_profile_option(p)
    p.set_defaults(func=lambda args: main(args.seed, args.duration, args.world_profile or "paper"))


def main(seed: int, duration_s: float, world_profile: str = "paper") -> int:
    """Fly, print, and return the exit code (0 when the vehicle landed or the time ran out, 2 on bad input)."""
    import numpy as np

    from vehicle_sim.autopilot.mission import MavCmd, paper_loop
    from vehicle_sim.autopilot.status import EventKind, MissionState
    from vehicle_sim.geodesy import Home
    from vehicle_sim.scenario import WORLD_PROFILES, Scenario
    from vehicle_sim.simulate import Simulation

    if not (math.isfinite(duration_s) and duration_s > 0.0):
        print(f"fly: --duration must be a positive number of seconds, got {duration_s}")
        return 2
    if world_profile not in WORLD_PROFILES:
        print(f"fly: unknown --world-profile {world_profile!r} (known: {', '.join(WORLD_PROFILES)})")
        return 2
    wall0 = time.perf_counter()
    home = Home()
    mission = paper_loop(home.lat_deg, home.lon_deg, side_m=SIDE_M, alt_rel_m=ALT_M)
    scenario = Scenario().with_profile(world_profile)
    sim = Simulation(mission=mission, scenario=scenario, params={"RTL_RETURN_ALT": ALT_M}, seed=seed, home=home)
    ap = sim.autopilot
    waypoints = [it.seq for it in mission if it.command == MavCmd.NAV_WAYPOINT]
    print(
        f"vehicle-sim fly: seed {seed}, home {home.lat_deg:.4f} N {home.lon_deg:.4f} E; "
        f"mission: {len(waypoints)} waypoints, a {SIDE_M:.0f} m square at {ALT_M:.0f} m, then return and land; "
        f"SR-CDKF in the loop"
    )
    print(
        f"{'t_s':>5} {'mode':7} {'arm':3} {'item':>4}  {'est N':>6} {'est E':>6} {'est D':>6}  "
        f"{'true N':>6} {'true E':>6} {'true D':>6}  {'err_m':>5} {'to_m':>5}  events"
    )
    started = False
    flew = False
    landed = False
    max_err_h_m = max_err_v_m = 0.0
    event_cursor = 0
    origins = _OriginCache(sim)
    t_stop_s = duration_s
    while sim.t_s < t_stop_s - 1e-9 and not landed:
        t_line_s = min(sim.t_s + 1.0, t_stop_s)
        while sim.t_s < t_line_s - 1e-9:
            sim.run_until(min(sim.t_s + CHECK_S, t_line_s))
            if not started and ap.status().arm_ready:
                started = ap.start_mission().accepted
            nav = sim.fc.nav
            origin = origins.get()
            if nav.pos_horiz_valid and origin is not None:
                err = np.asarray(nav.pos_ned_m) + origin - sim.world.truth.pos_ned_m
                max_err_h_m = max(max_err_h_m, math.hypot(err[0], err[1]))
                max_err_v_m = max(max_err_v_m, abs(float(err[2])))
            flew = flew or ap.in_air
            if flew and not ap.armed:
                landed = True
                break
        events = ap.events_since(event_cursor)
        event_cursor += len(events)
        print(_line(sim, origins.get(), [e.text for e in events]))

    truth = sim.world.truth
    wall_s = time.perf_counter() - wall0
    reached = [e.seq for e in ap.events_since(0) if e.kind == EventKind.ITEM_REACHED]
    n_wp = sum(seq in reached for seq in waypoints)
    from_home_m = math.hypot(float(truth.pos_ned_m[0]), float(truth.pos_ned_m[1]))
    if landed:
        outcome = f"landed at {truth.t_s:.1f} s, {from_home_m:.2f} m from home"
    else:
        outcome = (
            f"time ran out at {truth.t_s:.1f} s (--duration {duration_s:g}) in {ap.mode.name}, "
            f"{'armed' if ap.armed else 'disarmed'}, item {ap.mission.current}, "
            f"height {-float(truth.pos_ned_m[2]):.2f} m, {from_home_m:.2f} m from home"
        )
    complete = "mission complete" if ap.mission.state == MissionState.COMPLETE else "mission not complete"
    print(f"{outcome}; waypoints reached {n_wp}/{len(waypoints)}, {complete}")
    battery = ap.status().battery
    charge = f"; battery {battery.remaining:.1%} left ({battery.voltage_v:.2f} V)" if battery else ""
    print(
        f"max estimation error (estimate vs truth, once valid): {max_err_h_m:.2f} m horizontal, "
        f"{max_err_v_m:.2f} m vertical{charge}"
    )
    print(
        f"{truth.t_s:.1f} simulated s in {wall_s:.1f} wall s ({truth.t_s / wall_s:.1f}x real time; "
        f"start-up and numba compile/cache load included)"
    )
    return 0


class _OriginCache:
    """The estimator's origin in the world's NED frame, converted again only when it moves."""

    def __init__(self, sim) -> None:
        self._sim = sim
        self._key: tuple | None = None
        self._ned_m = None

    def get(self):
        """(3,) world NED of the estimator's origin, m; None before it has one."""
        nav = self._sim.fc.nav
        key = (nav.origin_lat_deg, nav.origin_lon_deg, nav.origin_alt_m)
        if nav.origin_lat_deg is None:
            return None
        if key != self._key:
            self._key, self._ned_m = key, self._sim.nav_origin_ned_m
        return self._ned_m


def _line(sim, origin, events: list[str]) -> str:
    """One status line: time, mode, estimate and truth in world NED, error, distance to target."""
    import numpy as np

    from vehicle_sim.autopilot.mission import POSITION_COMMANDS

    ap = sim.autopilot
    nav = sim.fc.nav
    truth = sim.world.truth
    t_pos = truth.pos_ned_m
    if origin is None:
        est = "     -      -      -"
        err = "    -"
    else:
        p = np.asarray(nav.pos_ned_m) + origin
        est = f"{p[0]:6.2f} {p[1]:6.2f} {p[2]:6.2f}"
        err = f"{float(np.linalg.norm(p - t_pos)):5.2f}"
    to = "    -"
    items = ap.mission.items
    if ap.armed and origin is not None:
        seq = ap.mission.current
        if seq < len(items) and items[seq].command in POSITION_COMMANDS:
            target = ap.item_to_ned(items[seq])
        else:  # return to launch or landing: home is the target
            target = ap.home.pos_ned_m if ap.home else None
        if target is not None:
            to = f"{math.hypot(nav.pos_ned_m[0] - target[0], nav.pos_ned_m[1] - target[1]):5.1f}"
    return (
        f"{truth.t_s:5.1f} {ap.mode.name:7} {'yes' if ap.armed else 'no':3} {ap.mission.current:4d}  {est}  "
        f"{t_pos[0]:6.2f} {t_pos[1]:6.2f} {t_pos[2]:6.2f}  {err} {to}  {'; '.join(events)}"
    )
