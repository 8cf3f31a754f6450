"""Calibration of the world profiles against real flight logs: ``vehicle-sim eval calibration``.

Three figures, measured the same way on a real log and on a simulated flight:

- **vibration**: per-axis RMS of the accelerometer (and gyro) about its 1 s moving
  mean in hover (onboard altitude above 2 m, speed under 1.5 m/s), at the rate the
  log holds the IMU. The real ArduCopter logs hold the IMU at 50 Hz after the
  autopilot's 20 Hz low-pass (``INS_ACCEL_FILTER``), so the simulated 250 Hz IMU
  goes through the same 20 Hz second-order low-pass and is kept every 5th sample
  before it is measured. What that limits: only the vibration that survives a 20 Hz
  filter is seen, so the figure checks the low-frequency residue (aliases, beats,
  airframe motion), not the blade-pass line itself; the simulated spectrum's
  blade-pass peak is checked against truth by the tests instead.
- **heading scatter**: the magnetometer's field direction in the reference frame
  (the onboard filter's attitude: ArduPilot's EKF on a real log, the SR-CDKF in simulation), its azimuth
  about its circular mean, RMS and maximum, in flight (altitude above 1 m).
- **GPS noise at rest**: horizontal position RMS about its mean per axis over the
  windows the vehicle stands still with its motors off (a quiet gyro) and a 3D fix.

The table prints the real figures (each log and pooled), the simulated ones on the
chosen profiles, and their ratio; ``--json`` writes the same.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vehicle_sim.samples import GpsSample, ImuSample, MagSample

_REPO = Path(__file__).resolve().parents[2]
#: The real logs (ArduPilot DataFlash): ../shared/data/real-flights beside the checkout (or
#: beside the folder of worktrees); absent on a checkout without them (no licence to ship them).
REAL_LOG_DIR = next(
    (d / "shared" / "data" / "real-flights" for d in (_REPO.parent, _REPO.parent.parent)
     if (d / "shared" / "data" / "real-flights").is_dir()),
    _REPO.parent / "shared" / "data" / "real-flights",
)  # fmt: skip
#: The figures the table compares, with their units.
COMPARED = (
    ("vibration_accel_mps2", "hover vibration, accel (m/s^2)"),
    ("vibration_gyro_rad_s", "hover vibration, gyro (rad/s)"),
    ("heading_scatter_deg", "mag heading scatter RMS (deg)"),
    ("heading_max_deg", "mag heading scatter max (deg)"),
    ("gps_rest_std_m", "GPS noise at rest, per axis (m)"),
)
#: The logged IMU rate and the autopilot's low-pass before logging, Hz.
LOG_IMU_RATE_HZ = 50.0
LOG_LPF_HZ = 20.0
#: Hover: onboard altitude above this, m, speed under HOVER_SPEED_MPS, for HOVER_MIN_S at least.
HOVER_ALT_M = 2.0
HOVER_SPEED_MPS = 1.5
HOVER_MIN_S = 5.0
#: In flight for the heading scatter: altitude above this, m.
FLYING_ALT_M = 1.0
#: At rest (motors off): the gyro's 1 s RMS about its mean under REST_GYRO_RAD_S, for REST_MIN_S at least.
REST_GYRO_RAD_S = 0.02
REST_MIN_S = 10.0
#: Rest windows are cut into pieces this long, so a long simulated rest and a real log's
#: short ones measure the same thing (the noise within ~20 s, the bias drift excluded), s.
REST_WINDOW_S = 20.0
#: Simulated flight: the hover scenario cut to this long, s; the GPS at rest: this long on the ground, s.
SIM_HOVER_S = 150.0
SIM_REST_S = 120.0


@dataclass(frozen=True, slots=True)
class Figures:
    """One flight's calibration figures (NaN where the flight has no such window).

    Attributes:
        vibration_accel_mps2: accel RMS about the 1 s mean in hover, norm of the three axes, m/s^2.
        vibration_gyro_rad_s: the same for the gyro, rad/s.
        heading_scatter_deg, heading_max_deg: magnetometer azimuth about its mean in flight, RMS and max, deg.
        gps_rest_std_m: horizontal GPS position RMS about the mean at rest, per axis, m.
        hover_s, flying_s, rest_s: seconds of each window used.
    """

    vibration_accel_mps2: float
    vibration_gyro_rad_s: float
    heading_scatter_deg: float
    heading_max_deg: float
    gps_rest_std_m: float
    hover_s: float
    flying_s: float
    rest_s: float


@dataclass(frozen=True, slots=True)
class Reference:
    """The attitude and position a flight's figures are measured against (EKF or truth).

    Attributes:
        t_s: times, s (N,); q_wxyz: attitude body -> NED (N, 4);
        alt_m: altitude above the start, m (N,); speed_mps: ground speed, m/s (N,).
    """

    t_s: np.ndarray
    q_wxyz: np.ndarray
    alt_m: np.ndarray
    speed_mps: np.ndarray


def _windows(t_s: np.ndarray, ok: np.ndarray, min_s: float) -> list[tuple[float, float]]:
    """The runs of ``ok`` lasting at least min_s, as (start, end) times."""
    out: list[tuple[float, float]] = []
    start = None
    for i, flag in enumerate(ok.tolist()):
        if flag and start is None:
            start = i
        if (not flag or i == len(ok) - 1) and start is not None:
            end = i if flag else i - 1
            if t_s[end] - t_s[start] >= min_s:
                out.append((float(t_s[start]), float(t_s[end])))
            start = None
    return out


def _quiet(gyro: np.ndarray, n: int) -> np.ndarray:
    """Per sample: the gyro's RMS about its mean over the n samples around it is under REST_GYRO_RAD_S."""
    if len(gyro) < n:
        return np.zeros(len(gyro), bool)
    kernel = np.ones(n) / n
    var = sum(np.convolve(gyro[:, j] ** 2, kernel, "same") - np.convolve(gyro[:, j], kernel, "same") ** 2
              for j in range(3))  # fmt: skip
    return np.sqrt(np.maximum(var, 0.0)) < REST_GYRO_RAD_S


def _inside(t: np.ndarray, windows: list[tuple[float, float]]) -> np.ndarray:
    m = np.zeros(t.shape, bool)
    for a, b in windows:
        m |= (t >= a) & (t <= b)
    return m


def _rms_about_moving_mean(t: np.ndarray, x: np.ndarray, windows: list[tuple[float, float]], rate_hz: float):
    """Per-axis RMS of x about its 1 s centred moving mean inside the windows (norm over axes)."""
    n = max(1, int(round(rate_hz)))
    kernel = np.ones(n) / n
    sq, count = np.zeros(x.shape[1]), 0
    for a, b in windows:
        seg = x[(t >= a) & (t <= b)]
        if len(seg) <= 2 * n:
            continue
        mean = np.stack([np.convolve(seg[:, j], kernel, mode="valid") for j in range(x.shape[1])], axis=1)
        resid = seg[n // 2 : n // 2 + len(mean)] - mean
        sq += (resid**2).sum(axis=0)
        count += len(resid)
    return float(np.sqrt((sq / count).sum())) if count else math.nan


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (N, 3) rotated by the unit quaternions q (N, 4), body -> NED."""
    w, u = q[:, :1], q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _nearest(t_ref: np.ndarray, t: np.ndarray) -> np.ndarray:
    i = np.clip(np.searchsorted(t_ref, t), 1, len(t_ref) - 1)
    return np.where(np.abs(t_ref[i - 1] - t) < np.abs(t_ref[i] - t), i - 1, i)


def lowpass_decimate(x: np.ndarray, rate_hz: float, cutoff_hz: float = LOG_LPF_HZ, out_hz: float = LOG_IMU_RATE_HZ):
    """The autopilot's logging path: a second-order Butterworth low-pass, then every k-th sample."""
    from scipy.signal import butter, lfilter

    b, a = butter(2, cutoff_hz / (0.5 * rate_hz))
    return lfilter(b, a, x, axis=0)[:: max(1, int(round(rate_hz / out_hz)))]


def measure(samples: Sequence[object], ref: Reference, imu_filtered: bool) -> Figures:
    """The figures of one flight from its sensor samples and reference.

    Args:
        samples: the flight's samples (`vehicle_sim.samples`).
        ref: the reference attitude and motion.
        imu_filtered: True when the IMU samples are already the logged ones (a real
            log); False for the simulator's raw 250 Hz IMU (sent through `lowpass_decimate`).
    """
    ok = np.isfinite(ref.alt_m) & np.isfinite(ref.speed_mps)
    hover = _windows(ref.t_s, ok & (ref.alt_m > HOVER_ALT_M) & (ref.speed_mps < HOVER_SPEED_MPS), HOVER_MIN_S)
    flying = _windows(ref.t_s, ok & (ref.alt_m > FLYING_ALT_M), 1.0)

    imu = [s for s in samples if isinstance(s, ImuSample)]
    t_imu = np.array([s.t_s for s in imu])
    acc = np.array([s.accel_mps2 for s in imu]).reshape(-1, 3)
    gyr = np.array([s.gyro_rad_s for s in imu]).reshape(-1, 3)
    rate = LOG_IMU_RATE_HZ
    if not imu_filtered and len(imu) > 1:
        raw_rate = 1.0 / float(np.median(np.diff(t_imu)))
        acc, gyr = lowpass_decimate(acc, raw_rate), lowpass_decimate(gyr, raw_rate)
        t_imu = t_imu[:: max(1, int(round(raw_rate / LOG_IMU_RATE_HZ)))]
    rest = [(a0, min(a0 + REST_WINDOW_S, b))
            for a, b in _windows(t_imu, _quiet(gyr, int(rate)), REST_MIN_S)
            for a0 in np.arange(a, b - REST_MIN_S, REST_WINDOW_S).tolist()]  # fmt: skip
    vib_a = _rms_about_moving_mean(t_imu, acc, hover, rate)
    vib_g = _rms_about_moving_mean(t_imu, gyr, hover, rate)

    mags = [s for s in samples if isinstance(s, MagSample)]
    t_mag = np.array([s.t_s for s in mags])
    inflight = _inside(t_mag, flying) if len(mags) else np.zeros(0, bool)
    scatter = peak = math.nan
    if inflight.any():
        m = np.array([s.field_body_gauss for s in mags])[inflight]
        q = ref.q_wxyz[_nearest(ref.t_s, t_mag[inflight])]
        good = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(m), axis=1)
        ned = _rotate(q[good], m[good])
        az = np.arctan2(ned[:, 1], ned[:, 0])
        mean = math.atan2(float(np.sin(az).mean()), float(np.cos(az).mean()))
        err = np.degrees(np.angle(np.exp(1j * (az - mean))))
        scatter, peak = float(np.sqrt(np.mean(err**2))), float(np.abs(err).max())

    fixes = [s for s in samples if isinstance(s, GpsSample) and s.fix_type >= 3]
    t_gps = np.array([s.t_s for s in fixes])
    gps_std = math.nan
    if fixes and rest:
        lat0 = math.radians(fixes[0].lat_deg)
        ne = np.array([[s.lat_deg * 111_320.0, s.lon_deg * 111_320.0 * math.cos(lat0)] for s in fixes])
        sq, count = 0.0, 0
        for a, b in rest:
            seg = ne[(t_gps >= a) & (t_gps <= b)]
            if len(seg) >= 5:
                sq += float(((seg - seg.mean(axis=0)) ** 2).sum())
                count += 2 * len(seg)
        gps_std = math.sqrt(sq / count) if count else math.nan

    def span(ws: list[tuple[float, float]]) -> float:
        return float(sum(b - a for a, b in ws))

    return Figures(vib_a, vib_g, scatter, peak, gps_std, span(hover), span(flying), span(rest))


def pooled(figures: Sequence[Figures]) -> Figures:
    """Figures over several flights: each RMS pooled by the seconds it was measured over, maxima the max."""

    def rms(name: str, weight: str) -> float:
        pairs = [(getattr(f, name), getattr(f, weight)) for f in figures if math.isfinite(getattr(f, name))]
        total = sum(w for _, w in pairs)
        return math.sqrt(sum(v * v * w for v, w in pairs) / total) if total > 0 else math.nan

    peaks = [f.heading_max_deg for f in figures if math.isfinite(f.heading_max_deg)]
    return Figures(
        rms("vibration_accel_mps2", "hover_s"),
        rms("vibration_gyro_rad_s", "hover_s"),
        rms("heading_scatter_deg", "flying_s"),
        max(peaks) if peaks else math.nan,
        rms("gps_rest_std_m", "rest_s"),
        sum(f.hover_s for f in figures),
        sum(f.flying_s for f in figures),
        sum(f.rest_s for f in figures),
    )


def real_figures(path: Path) -> Figures:
    """The figures of one real DataFlash log, against its onboard EKF."""
    from vehicle_sim.replay.dataflash import read_dataflash

    log = read_dataflash(path)
    ob = log.onboard
    alt = -(ob.pos_ned_m[:, 2] - np.nanmedian(ob.pos_ned_m[: max(1, len(ob.t_s) // 50), 2]))
    ref = Reference(ob.t_s, ob.q_wxyz, alt, np.linalg.norm(ob.vel_ned_mps, axis=1))
    return measure(log.samples, ref, imu_filtered=True)


def simulated_figures(profile: str, seed: int = 0) -> Figures:
    """The figures of a simulated flight on ``profile``: the hover scenario, plus a rest on the ground.

    The samples are the ones the flight computer's SR-CDKF received (a recording
    estimator); the reference attitude is that filter's, as the onboard EKF is on a
    real log (the windows come from the truth's altitude and speed).
    """
    from vehicle_sim.autopilot.flight_computer import nav_config_from_params
    from vehicle_sim.autopilot.params import ParamStore
    from vehicle_sim.evaluation.scenarios import resolve
    from vehicle_sim.nav.estimator import Estimator
    from vehicle_sim.simulate import simulate
    from vehicle_sim.world.world import World

    sc = resolve("hover").with_profile(profile).shortened(SIM_HOVER_S)
    seen: list[object] = []

    class Recording(Estimator):
        def handle(self, sample: object) -> None:
            seen.append(sample)
            super().handle(sample)

    nav = nav_config_from_params(ParamStore(sc.params))
    r = simulate(mission=sc.mission, scenario=sc.world, params=sc.params, duration_s=sc.duration_s, seed=seed,
                 commands=sc.commands, home=sc.home, log_rate_hz=LOG_IMU_RATE_HZ,
                 estimator_factory=lambda world: Recording("srcdkf", "error15", nav))  # fmt: skip
    tr = r.truth
    ref = Reference(r.t_s, r.estimate.q_wxyz, -tr.pos_ned_m[:, 2], np.linalg.norm(tr.vel_ned_mps, axis=1))
    flight = measure(seen, ref, imu_filtered=False)

    # GPS at rest: the world alone, motors off, on the ground.
    world = World(scenario=sc.world, seed=seed, home=sc.home)
    rest = world.advance(SIM_REST_S, np.zeros(4))
    tt = np.arange(0.0, SIM_REST_S, 0.1)
    still = Reference(tt, np.tile([1.0, 0.0, 0.0, 0.0], (len(tt), 1)), np.zeros_like(tt), np.zeros_like(tt))
    at_rest = measure(rest, still, imu_filtered=False)
    return Figures(**{**asdict(flight), "gps_rest_std_m": at_rest.gps_rest_std_m, "rest_s": at_rest.rest_s})


def _cell(v: float) -> str:
    return f"{v:8.3f}" if math.isfinite(v) else f"{'-':>8}"


def format_table(real: Figures | None, simulated: dict[str, Figures]) -> str:
    """Real vs simulated, with the ratio simulated / real for each profile."""
    head = f"{'figure':34s} {'real':>8}" + "".join(f" {p:>10} {'ratio':>6}" for p in simulated)
    lines = [head, "-" * len(head)]
    for key, label in COMPARED:
        r = getattr(real, key) if real is not None else math.nan
        row = f"{label:34s} {_cell(r)}"
        for fig in simulated.values():
            v = getattr(fig, key)
            ratio = v / r if math.isfinite(r) and r > 0 and math.isfinite(v) else math.nan
            row += f"   {_cell(v)} {ratio:6.2f}" if math.isfinite(ratio) else f"   {_cell(v)} {'-':>6}"
        lines.append(row)
    return "\n".join(lines)


def main(profile: str | None, seed: int, json_path: str | None) -> int:
    """``vehicle-sim eval calibration``: print (and with json_path write) the real-vs-simulated table."""
    import json
    import sys

    from vehicle_sim.files import write_text_atomic
    from vehicle_sim.scenario import WORLD_PROFILES
    from vehicle_sim.replay.logdata import LogReadError

    if profile is not None and profile not in WORLD_PROFILES:
        print(f"vehicle-sim eval: error: unknown --world-profile {profile!r} (known: {', '.join(WORLD_PROFILES)})",
              file=sys.stderr)  # fmt: skip
        return 2
    logs = sorted(REAL_LOG_DIR.glob("*.BIN")) if REAL_LOG_DIR.is_dir() else []
    per_log: dict[str, Figures] = {}
    for path in logs:
        print(f"calibration: reading {path.name}", file=sys.stderr, flush=True)
        try:
            per_log[path.name] = real_figures(path)
        except LogReadError as exc:
            print(f"calibration: {path.name}: skipped ({exc})", file=sys.stderr)
    if not per_log:
        print(f"calibration: no real logs in {REAL_LOG_DIR}: the simulated figures only", file=sys.stderr)
    real = pooled(list(per_log.values())) if per_log else None
    simulated: dict[str, Figures] = {}
    for p in (profile,) if profile else WORLD_PROFILES:
        print(f"calibration: flying a {SIM_HOVER_S:.0f} s hover on the {p} profile (seed {seed})", file=sys.stderr,
              flush=True)  # fmt: skip
        simulated[p] = simulated_figures(p, seed)
    for name, fig in per_log.items():
        print(f"{name}: " + ", ".join(f"{k} {getattr(fig, k):.3f}" for k, _ in COMPARED), file=sys.stderr)
    print(format_table(real, simulated))
    if json_path:

        def clean(f: Figures | None) -> dict | None:
            return None if f is None else {k: (v if math.isfinite(v) else None) for k, v in asdict(f).items()}

        payload = {"real": clean(real), "real_logs": {n: clean(f) for n, f in per_log.items()},
                   "simulated": {p: clean(f) for p, f in simulated.items()}, "seed": seed}  # fmt: skip
        write_text_atomic(Path(json_path), json.dumps(payload, indent=2, allow_nan=False) + "\n")
    return 0
