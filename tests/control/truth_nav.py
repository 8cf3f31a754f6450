"""A perfect estimator for control tests: the world's truth as a NavSolution.

Allowed only in tests: it separates control error from estimation error. It
reads the world's state vector directly (``World.truth`` builds a full snapshot,
too slow at 250 Hz) and the slowly varying gyro bias from ``World.truth`` at 10 Hz.
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.samples import Sample
from vehicle_sim.world import dynamics
from vehicle_sim.world.world import World


class TruthNav:
    """The truth, all validity flags set; `invalid_from_s` makes it report an invalid attitude.

    Args:
        world: the world to read.
        invalid_from_s: from this time on the solution says attitude/velocity invalid.
    """

    def __init__(self, world: World, invalid_from_s: float = np.inf) -> None:
        self._world = world
        self._home = world.home
        self._invalid_from_s = invalid_from_s
        self._bias = np.zeros(3)
        self._t_bias_s = -np.inf
        self.aid: dict = {}
        self.fault_flags = 0

    def handle(self, sample: Sample) -> None:
        """Samples are not needed: the truth is read directly."""

    def solution(self) -> NavSolution:
        """The truth now."""
        w = self._world
        t = w.t_s
        if t - self._t_bias_s >= 0.1:
            self._bias = w.truth.gyro_bias_rad_s
            self._t_bias_s = t
        x = w._x  # the state vector: fast access for a 250 Hz perfect estimator
        ok = t < self._invalid_from_s
        return NavSolution(
            t_s=t,
            pos_ned_m=x[dynamics.POS].copy(),
            vel_ned_mps=x[dynamics.VEL].copy(),
            q_wxyz=x[dynamics.QUAT].copy(),
            gyro_bias_rad_s=self._bias,
            accel_bias_mps2=np.zeros(3),
            pos_horiz_accuracy_m=0.01,
            pos_vert_accuracy_m=0.01,
            attitude_valid=ok,
            velocity_valid=ok,
            pos_horiz_valid=True,
            pos_vert_valid=True,
            origin_lat_deg=self._home.lat_deg,
            origin_lon_deg=self._home.lon_deg,
            origin_alt_m=self._home.alt_amsl_m,
        )
