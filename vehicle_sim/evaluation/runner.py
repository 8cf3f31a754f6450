"""Fly one eval scenario with one estimator and score it.

`run(...)` builds the estimator the flight computer would (tuned by the
CDKF_* parameters of the scenario's table) wrapped in the recording proxy,
runs `simulate`, and returns the report with the histories for plotting.
The first run of each estimator kind in a process is preceded by a short
warm-up flight so that compilation is not counted in ``wall_s``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from vehicle_sim.autopilot.flight_computer import nav_config_from_params
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.evaluation.recorder import Recording, RecordingEstimator
from vehicle_sim.evaluation.report import score
from vehicle_sim.evaluation.scenarios import EvalScenario
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.simulate import SimResult, simulate
from vehicle_sim.world.world import World, WorldConfig

ESTIMATORS = ("srcdkf", "ekf")
ATTITUDE_MODES = ("error15", "additive16")
#: Simulated seconds of the warm-up flight (alignment, arming, lift-off).
WARMUP_S = 4.0


@dataclass(frozen=True, slots=True)
class EvalRun:
    """One scored run.

    Attributes:
        report: the JSON object.
        result: the closed-loop histories.
        recording: the estimator proxy's records.
        scenario: what was flown.
    """

    report: dict
    result: SimResult
    recording: Recording
    scenario: EvalScenario


def check_choice(estimator: str, attitude_mode: str) -> None:
    """Raise ValueError for an estimator / attitude combination that does not exist."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    if attitude_mode not in ATTITUDE_MODES:
        raise ValueError(f"attitude mode must be one of {', '.join(ATTITUDE_MODES)}, got {attitude_mode!r}")
    if estimator == "ekf" and attitude_mode != "error15":
        raise ValueError("the EKF baseline implements --attitude error15 only")


_warm: set[str] = set()


def warm_kernels(scenario: EvalScenario, estimator: str, attitude_mode: str) -> None:
    """Fly the short untimed warm-up once per estimator kind and process (numba compiles or loads its kernels)."""
    key = f"{estimator}/{attitude_mode}"
    if key in _warm:
        return
    params = ParamStore(scenario.params)
    simulate(
        duration_s=WARMUP_S, params=scenario.params, seed=0, home=scenario.home,
        estimator_factory=lambda w: Estimator(estimator, attitude_mode, nav_config_from_params(params)),
    )
    _warm.add(key)


def run(
    scenario: EvalScenario,
    estimator: str = "srcdkf",
    attitude_mode: str = "error15",
    seed: int = 0,
    progress: Callable[[float], None] | None = None,
    warm_up: bool = True,
    world_config: WorldConfig | None = None,
) -> EvalRun:
    """Fly `scenario` and score it.

    Args:
        scenario: what to fly.
        estimator: "srcdkf" or "ekf".
        attitude_mode: "error15" or "additive16" (SR-CDKF only).
        seed: the world seed (same seed, same sensor streams for both estimators).
        progress: called with the simulated time every 30 s of it.
        warm_up: fly a short untimed flight first (once per estimator kind and process).
        world_config: vehicle and sensor models (default `WorldConfig()`; campaigns scale sensor errors).

    Raises:
        ValueError: a bad estimator/attitude choice, or a mission or parameter the vehicle refuses.
    """
    check_choice(estimator, attitude_mode)
    if warm_up:
        warm_kernels(scenario, estimator, attitude_mode)
    params = ParamStore(scenario.params)
    proxies: list[RecordingEstimator] = []

    def factory(world: World) -> RecordingEstimator:
        inner = Estimator(estimator, attitude_mode, nav_config_from_params(params))
        proxy = RecordingEstimator(inner, world, disturbance=scenario.harness, progress=progress)
        proxies.append(proxy)
        return proxy

    t0 = time.perf_counter()
    result = simulate(
        mission=scenario.mission,
        scenario=scenario.world,
        params=scenario.params,
        duration_s=scenario.duration_s,
        seed=seed,
        commands=scenario.commands,
        home=scenario.home,
        world_config=world_config,
        estimator_factory=factory,
    )
    wall_s = time.perf_counter() - t0
    rec = proxies[0].recording()
    return EvalRun(score(scenario, estimator, attitude_mode, seed, result, rec, wall_s), result, rec, scenario)
