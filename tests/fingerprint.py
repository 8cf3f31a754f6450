"""Closed-loop fingerprints: a sha256 of what a short flight produced, to prove a refactor bit-identical.

Flies a short closed-loop hover and the start of the ``loop`` scenario through
``simulate()`` with each filter variant and prints one hash per run over the
truth, estimate, covariance and motor-command histories. Record the hashes
before a change that must not change numbers and compare after::

    .venv/bin/python -m tests.fingerprint

A tool, not a test: floating point may differ across CPUs and library builds,
so hashes are only comparable on one machine.
"""

from __future__ import annotations

import hashlib

import numpy as np

from vehicle_sim.autopilot.flight_computer import nav_config_from_params
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.evaluation.scenarios import resolve
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.samples import ImuSample
from vehicle_sim.simulate import simulate

#: (scenario, simulated seconds) flown for each variant.
RUNS = (("hover", 30.0), ("loop", 40.0))
VARIANTS = (("srcdkf", "error15"), ("srcdkf", "additive16"), ("ekf", "error15"))


class _CovarianceHashing(Estimator):
    """The estimator, hashing its covariance after every IMU sample."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.cov_hash = hashlib.sha256()

    def handle(self, sample: object) -> None:
        super().handle(sample)
        if isinstance(sample, ImuSample) and self.aligned:
            self.cov_hash.update(np.ascontiguousarray(self.covariance()).tobytes())


def fingerprint(scenario_name: str, duration_s: float, kind: str, attitude: str) -> str:
    """The sha256 of one run's truth, estimate, covariance and motor-command histories."""
    sc = resolve(scenario_name).shortened(duration_s)
    params = ParamStore(sc.params)
    made: list[_CovarianceHashing] = []

    def factory(world) -> _CovarianceHashing:
        made.append(_CovarianceHashing(kind, attitude, nav_config_from_params(params)))
        return made[0]

    r = simulate(mission=sc.mission, scenario=sc.world, params=sc.params, duration_s=sc.duration_s, seed=0,
                 commands=sc.commands, home=sc.home, estimator_factory=factory)
    h = hashlib.sha256()
    for a in (r.t_s, r.truth.pos_ned_m, r.truth.vel_ned_mps, r.truth.q_wxyz, r.estimate.pos_ned_m,
              r.estimate.vel_ned_mps, r.estimate.q_wxyz, r.estimate.gyro_bias_rad_s, r.estimate.accel_bias_mps2,
              r.estimate.pos_horiz_accuracy_m, r.estimate.pos_vert_accuracy_m, r.setpoints.motor_cmd_rad_s):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(made[0].cov_hash.digest())
    return h.hexdigest()


def main() -> None:
    for name, duration in RUNS:
        for kind, attitude in VARIANTS:
            print(f"{name:6s} {duration:5.1f} s {kind:6s} {attitude:10s} {fingerprint(name, duration, kind, attitude)}",
                  flush=True)


if __name__ == "__main__":
    main()
