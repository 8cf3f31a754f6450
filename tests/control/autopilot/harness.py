"""Drive an Autopilot with synthetic navigation solutions (no physics)."""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.autopilot.commander import Autopilot, AutopilotInputs
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import BatteryState
from vehicle_sim.geodesy import Home, ned_to_geodetic
from vehicle_sim.nav.solution import NavSolution

HOME = Home()


def nav_at(
    pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), valid=True, horiz_valid=None, t_s=0.0, origin=True
) -> NavSolution:
    """A navigation solution at a NED position, all flags `valid`."""
    z = np.zeros(3)
    o = (HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m) if origin else (None, None, None)
    return NavSolution(
        t_s, np.array(pos, float), np.array(vel, float), np.array([1.0, 0, 0, 0]), z, z, 0.5, 0.5,
        valid, valid, valid if horiz_valid is None else horiz_valid, valid, *o,
    )


def latlon(north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = ned_to_geodetic(np.array([north_m, east_m, 0.0]), HOME)
    return lat, lon


class Harness:
    """An autopilot and a fake vehicle that sits wherever the test puts it."""

    def __init__(self, **params: float) -> None:
        self.ap = Autopilot(ParamStore(params))
        self.t_s = 0.0
        self.pos = (0.0, 0.0, 0.0)
        self.vel = (0.0, 0.0, 0.0)
        self.gps = True
        self.valid = True
        self.horiz_valid: bool | None = None
        self.origin = True
        self.estimator_ok = True
        self.thrust = 1.0
        self.battery: BatteryState | None = None
        self._t_fix = -math.inf

    def tick(self, n: int = 1) -> None:
        """Advance n autopilot ticks (0.1 s each)."""
        for _ in range(n):
            self.t_s += 0.1
            if self.gps:
                self._t_fix = self.t_s
            self.ap.update(
                AutopilotInputs(
                    t_s=self.t_s,
                    nav=nav_at(self.pos, self.vel, self.valid, self.horiz_valid, self.t_s, self.origin),
                    estimator_ok=self.estimator_ok,
                    gps_fix_type=3 if self.gps else 0,
                    t_last_gps_fix_s=self._t_fix,
                    thrust_fraction_of_hover=self.thrust,
                    battery=self.battery,
                )
            )

    def fly_to_goal(self, n: int = 1) -> None:
        """Teleport to the current goal's target, then tick."""
        for _ in range(n):
            self.pos = self.ap.goal.target_ned_m
            self.tick()

    def airborne(self, alt_m: float = 5.0) -> None:
        """Arm, take off and finish the climb."""
        self.tick()
        assert self.ap.arm().accepted
        assert self.ap.takeoff(alt_m).accepted
        self.fly_to_goal(2)

    def kinds(self):
        return [e.kind for e in self.ap.events_since(0)]
