"""A recorded world flight and the estimates it produced: the "change indication" file.

``tests/nav/data/reference_flight.npz`` holds a short scripted world flight (a
10 m square at 3 m, 3 m/s wind) packed per sample type, and the estimate
history of three filter variants on it. Sample values are
stored as float32 (the file stays small; the estimator reads them back as the
same float64 values every time), times as integer microseconds, GPS fixes as
float64.

Regenerate after an intended numerical change (and say so in review)::

    .venv/bin/python -m tests.nav.reference_stream
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

PATH = Path(__file__).parent / "data" / "reference_flight.npz"
FLIGHT_S = 12.0
EVERY_N_IMU = 50
VARIANTS = {
    "srcdkf": {"kind": "srcdkf", "attitude": "error15"},
    "additive16": {"kind": "srcdkf", "attitude": "additive16"},
    "ekf": {"kind": "ekf", "attitude": "error15"},
}
ROW_FIELDS = (
    "t", "pos", "vel", "q", "bg", "ba", "cov_diag", "acc_h", "acc_v", "valid", "flags", "ratios",
)


def _us(times: list) -> np.ndarray:
    """Times as integer microseconds (exact on reload, compresses well)."""
    return np.round(np.array(times) * 1e6).astype(np.int64)


def record() -> list:
    """Fly the reference flight on the world (only needed to regenerate the file)."""
    from vehicle_sim.scenario import Scenario, WindConfig
    from vehicle_sim.world.scripted import FlightPlan, fly_scripted
    from vehicle_sim.world.world import World

    world = World(seed=3, scenario=Scenario(wind=WindConfig(mean_speed_mps=3.0)))
    return fly_scripted(world, FlightPlan.square(side_m=10.0, alt_m=3.0, hold_s=0.0), FLIGHT_S).samples


def pack(samples: list) -> dict[str, np.ndarray]:
    """Per-type arrays of the samples the estimator uses, plus their arrival order."""
    kinds = (ImuSample, MagSample, GpsSample, BaroSample, FlowSample, RangeSample)
    kept = [s for s in samples if isinstance(s, kinds)]
    by = {k: [s for s in kept if isinstance(s, k)] for k in kinds}
    imu, mag, gps, baro, flow, rng = (by[k] for k in kinds)
    return {
        "order": np.array([kinds.index(type(s)) for s in kept], dtype=np.int8),
        "imu_t": _us([s.t_s for s in imu]),
        "imu_f32": np.array([np.r_[s.gyro_rad_s, s.accel_mps2, s.dt_s, s.temperature_c] for s in imu],
                            dtype=np.float32),
        "mag_t": _us([s.t_s for s in mag]),
        "mag_f32": np.array([s.field_body_gauss for s in mag], dtype=np.float32),
        "gps_t": _us([[s.t_s, s.t_pps_s] for s in gps]),
        "gps": np.array([[s.lat_deg, s.lon_deg, s.alt_amsl_m, *s.vel_ned_mps, s.fix_type,
                          s.satellites, s.eph_m, s.epv_m, s.sacc_mps] for s in gps]),
        "baro_t": _us([s.t_s for s in baro]),
        "baro_f32": np.array([[s.alt_m, s.pressure_pa, s.temperature_c] for s in baro], dtype=np.float32),
        "flow_t": _us([s.t_s for s in flow]),
        "flow_f32": np.array([[s.integration_time_s, *s.integrated_flow_rad,
                               *(s.integrated_gyro_rad if s.integrated_gyro_rad is not None else (np.nan,) * 3),
                               s.quality, s.distance_m] for s in flow], dtype=np.float32),
        "range_t": _us([s.t_s for s in rng]),
        "range_f32": np.array([[s.distance_m, s.min_distance_m, s.max_distance_m, s.valid] for s in rng],
                              dtype=np.float32),
    }


def unpack(d) -> list:
    """The sample stream back from ``pack``'s arrays, in arrival order."""
    def rows(key: str) -> zip:
        return zip((d[f"{key}_t"] * 1e-6).tolist(), d[key].astype(float) if key == "gps" else d[f"{key}_f32"].astype(float))

    streams = [
        iter([ImuSample(t, r[6], r[:3].copy(), r[3:6].copy(), r[7]) for t, r in rows("imu")]),
        iter([MagSample(t, r.copy()) for t, r in rows("mag")]),
        iter([GpsSample(t[0], t[1], *r[:3], r[3:6].copy(), int(r[6]), int(r[7]), r[8], r[9], r[10])
              for t, r in rows("gps")]),
        iter([BaroSample(t, *r) for t, r in rows("baro")]),
        iter([FlowSample(t, r[0], r[1:3].copy(), None if np.isnan(r[3]) else r[3:6].copy(), int(r[6]), r[7])
              for t, r in rows("flow")]),
        iter([RangeSample(t, r[0], r[1], r[2], bool(r[3])) for t, r in rows("range")]),
    ]
    return [next(streams[k]) for k in d["order"]]


def history(samples: list, kind: str, attitude: str) -> dict[str, np.ndarray]:
    """Estimates after every ``EVERY_N_IMU``-th aligned IMU sample, and the final covariance."""
    est = Estimator(kind=kind, attitude=attitude)
    rows: dict[str, list] = {k: [] for k in ROW_FIELDS}
    n = 0
    for s in samples:
        est.handle(s)
        if not isinstance(s, ImuSample) or not est.aligned:
            continue
        n += 1
        if n % EVERY_N_IMU:
            continue
        sol = est.solution()
        h = est.status()
        for key, v in (("t", sol.t_s), ("pos", sol.pos_ned_m), ("vel", sol.vel_ned_mps), ("q", sol.q_wxyz),
                       ("bg", sol.gyro_bias_rad_s), ("ba", sol.accel_bias_mps2),
                       ("cov_diag", np.diag(est.covariance())), ("acc_h", sol.pos_horiz_accuracy_m),
                       ("acc_v", sol.pos_vert_accuracy_m),
                       ("valid", [sol.attitude_valid, sol.velocity_valid, sol.pos_horiz_valid, sol.pos_vert_valid]),
                       ("flags", h.flags),
                       ("ratios", [h.vel_ratio, h.pos_horiz_ratio, h.pos_vert_ratio, h.mag_ratio, h.hagl_ratio])):
            rows[key].append(np.array(v, dtype=float))
    out = {k: np.array(v) for k, v in rows.items()}
    out["final_cov"] = est.covariance()
    out["final_x"] = est.filt.x.copy()
    out["final_named"] = np.array(list(est.status().named_values().values()))
    out["counts"] = np.array([est.replayed_windows, est.resets, sum(est.refused.values())], dtype=float)
    return out


def main() -> None:
    """Record the flight, run the variants, write the file."""
    packed = pack(record())
    samples = unpack(packed)
    out = dict(packed)
    for name, kw in VARIANTS.items():
        for k, v in history(samples, **kw).items():
            out[f"{name}/{k}"] = v
    PATH.parent.mkdir(exist_ok=True)
    np.savez_compressed(PATH, **out)


if __name__ == "__main__":
    main()
