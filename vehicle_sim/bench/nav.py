"""Speed figures of the navigation filters for `vehicle-sim bench` (provider "nav").

Each figure is the median CPU time (thread time, so other processes on the
shared machine do not count) of one compiled update called from Python, in
microseconds; the state comes from a short static alignment so the factors
are realistic. ``srcdkf_gps_repropagation_us`` is one delayed GPS fusion through
``Estimator.handle`` including the replay to now (120 ms lag at 250 Hz, with the
in-window mag/baro updates). ``solution_us`` / ``status_us``: building the
NavSolution after a sample / the health summary. ``srcdkf_to_ekf_cost_ratio`` is the estimators'
CPU time per simulated second over a recorded scripted-world square loop
(``vehicle_sim.world.scripted``).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav import ins
from vehicle_sim.nav.ekf import ekf_measure, ekf_predict
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.runner import run
from vehicle_sim.samples import BaroSample, GpsSample, ImuSample, MagSample

def _median_batch_us(fn: Callable[[], object], batch: int = 50, rounds: int = 15) -> float:
    """Median over rounds of the mean of a batch (thread_time resolution is coarse)."""
    fn()
    out = []
    for _ in range(rounds):
        t0 = time.thread_time_ns()
        for _ in range(batch):
            fn()
        out.append((time.thread_time_ns() - t0) / batch)
    return float(np.median(out)) / 1e3


def _static_stream(t_end_s: float, rng: np.random.Generator) -> list:
    """A vehicle at rest at home: IMU 250 Hz, mag/baro 50 Hz, GPS 10 Hz with 120 ms lag."""
    home = geodesy.Home()
    field = geodesy.home_magnetic_field(home).field_ned_gauss
    out: list = []
    dt = 0.004
    k = 0
    gps_epochs = []
    while k * dt < t_end_s:
        k += 1
        t = k * dt
        out.append(ImuSample(t, dt, rng.normal(0, 1e-3, 3), np.array([0, 0, -9.80665]) + rng.normal(0, 0.05, 3)))
        if k % 5 == 0:
            out.append(MagSample(t, np.asarray(field) + rng.normal(0, 2e-3, 3)))
            out.append(BaroSample(t, home.alt_amsl_m + rng.normal(0, 0.1), 101325.0))
        if k % 25 == 0:
            gps_epochs.append(t)
        while gps_epochs and gps_epochs[0] + 0.12 <= t + 1e-9:
            te = gps_epochs.pop(0)
            lat, lon, alt = geodesy.ned_to_geodetic(rng.normal(0, 0.2, 3), home)
            out.append(GpsSample(te + 0.12, te, lat, lon, alt, rng.normal(0, 0.05, 3), 3, 14, 0.8, 1.5, 0.2))
    return out


@functools.cache
def _loop_samples() -> tuple:
    """The recorded square loop's samples: flown once per process, the same in every repeat."""
    from vehicle_sim.scenario import Scenario, WindConfig
    from vehicle_sim.world.scripted import FlightPlan, fly_scripted
    from vehicle_sim.world.world import World

    world = World(seed=0, scenario=Scenario(wind=WindConfig(mean_speed_mps=3.0)))
    return tuple(fly_scripted(world, FlightPlan.square(side_m=30.0, alt_m=5.0), 75.0).samples)


def measure() -> dict[str, float | dict[str, float]]:
    """One repeat of the nav figures (see the module docstring)."""
    rng = np.random.default_rng(0)
    stream = _static_stream(4.0, rng)
    est = Estimator()
    for s in stream:
        est.handle(s)
    f = est.filt
    x, S = f.x.copy(), f.S.copy()
    P = S @ S.T
    sigma, Sq, _ = est.noise.factors(0.004)
    gyro, accel = np.array([0.01, -0.02, 0.03]), np.array([0.1, -0.1, -9.8])
    mag_ref = np.array(est.mag.field_ref_ned_gauss)
    cases = {
        "gps": (ins.SENSOR_GPS_PV, np.r_[x[ins.st.POS] + 0.1, x[ins.st.VEL]], np.r_[np.full(3, 0.8), np.full(3, 0.3)], np.zeros(1)),
        "mag": (ins.SENSOR_MAG, np.asarray(stream[-3].field_body_gauss) if isinstance(stream[-3], MagSample) else mag_ref, np.full(3, 0.015), mag_ref),
        "heading": (ins.SENSOR_HEADING, np.array([0.01]), np.array([0.05]), np.zeros(1)),
        "baro": (ins.SENSOR_BARO, np.array([0.05]), np.array([0.3]), np.array([0.0])),
        "flow": (ins.SENSOR_FLOW, np.array([0.01, -0.01]), np.array([0.15, 0.15]), np.array([5.0])),
    }
    out: dict[str, float | dict[str, float]] = {
        "srcdkf_time_update_us": _median_batch_us(lambda: ins.srcdkf_predict(x, S, 0, gyro, accel, 0.004, sigma, Sq)),
        "ekf_time_update_us": _median_batch_us(lambda: ekf_predict(x, P, gyro, accel, 0.004, sigma, Sq)),
        "srcdkf_measurement_update_us": {
            k: _median_batch_us(lambda c=c: ins.srcdkf_measure(x, S, 0, c[0], c[1], c[2], c[3])) for k, c in cases.items()
        },
        "ekf_measurement_update_us": {
            k: _median_batch_us(lambda c=c: ekf_measure(x, P, c[0], c[1], c[2], c[3])) for k, c in cases.items()
        },
    }
    # One delayed GPS fusion with replay: time handle() of the next fixes in the stream.
    more = _static_stream(6.0, np.random.default_rng(1))
    gps_times = []
    for s in more:
        if s.t_s <= est.t_s:
            continue
        if isinstance(s, GpsSample):
            t0 = time.thread_time_ns()
            est.handle(s)
            gps_times.append(time.thread_time_ns() - t0)
        else:
            est.handle(s)
    out["srcdkf_gps_repropagation_us"] = float(np.median(gps_times)) / 1e3
    out["solution_us"] = _median_batch_us(lambda: (_drop_solution(est), est.solution()))
    out["status_us"] = _median_batch_us(est.status)
    samples = _loop_samples()
    sim_s = samples[-1].t_s
    for kind in ("srcdkf", "ekf"):
        e = Estimator(kind=kind)
        core = _time_core(e)
        hist = run(samples, every_n_imu=10**9, estimator=e)
        out[f"{kind}_cpu_ms_per_sim_s"] = hist.cpu_s / sim_s * 1e3
        out[f"{kind}_core_cpu_ms_per_sim_s"] = core[0] / sim_s * 1e3
    out["srcdkf_to_ekf_cost_ratio"] = out["srcdkf_cpu_ms_per_sim_s"] / out["ekf_cpu_ms_per_sim_s"]
    out["srcdkf_to_ekf_core_cost_ratio"] = out["srcdkf_core_cpu_ms_per_sim_s"] / out["ekf_core_cpu_ms_per_sim_s"]
    return out


def _drop_solution(est: Estimator) -> None:
    """Forget the cached solution, as the next sample would (so ``solution()`` builds it)."""
    est._solution = None


def _time_core(est: Estimator) -> list[float]:
    """Make the estimator's core filter accumulate its own CPU seconds into the returned cell."""
    cell = [0.0]
    original_init = est._align_step

    def wrap(obj, name):
        fn = getattr(obj, name)

        def timed(*a):
            t0 = time.thread_time()
            r = fn(*a)
            cell[0] += time.thread_time() - t0
            return r

        setattr(obj, name, timed)

    def align_then_wrap(s):
        original_init(s)
        if est.filt is not None and not hasattr(est.filt, "_timed"):
            est.filt._timed = True
            wrap(est.filt, "predict")
            wrap(est.filt, "imu_tick")
            wrap(est.filt, "predict_run")
            wrap(est.filt, "candidate")
            wrap(est.filt, "gated_update")

    est._align_step = align_then_wrap
    return cell
