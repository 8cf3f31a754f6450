"""IMU: gyro and accelerometer at 250 Hz (docs/sensors-and-vehicle.md sections 4.1, 4.2, 5).

Per axis, after averaging the truth over the sample window (integrate-and-dump)::

    y = (1 + s) M x + b_0 + b_GM + b_RW + k_T (T - T_0) + n

- white noise n: sigma_d = N sqrt(f_s) from the density N (Kalibr / IEEE-952
  convention: the Allan deviation at 1 s equals N);
- b_GM: Gauss-Markov, b' = phi b + sigma sqrt(1 - phi^2) xi, phi = exp(-dt / T_c);
- b_RW: random walk, b' = b + K sqrt(dt) xi (K in units/s/sqrt(Hz));
- b_0, k_T, s, M: drawn once per run (turn-on bias, temperature coefficient,
  scale factor, misalignment = I + random off-diagonals);
- temperature T(t) = T_ambient + rise (1 - exp(-t / tau)), a warm-up.

Vibration (off by default, the ``realistic`` world profile turns it on): each
rotor shakes the board at its blade-pass frequency 2 Omega / 2 pi (two blades,
about 134 Hz in hover) and the second harmonic, with an amplitude growing with
Omega^2 (the rotor's force), given at a reference rotor speed. `imu_vibrate`
adds it to the truth at the physics rate and clips at the sensor's range
*before* the integrate-and-dump average, so it aliases (134 Hz -> 116 Hz,
268 Hz -> 18 Hz at 250 Hz) and clips as on a real board.

Digital low-pass (off by default; the realistic profile): the sensor's own
DLPF, a second-order Butterworth at its internal sample rate (the physics rate)
between the clipped ADC samples and the integrate-and-dump, as the MPU-6000's
``DLPF_CFG`` (ArduPilot sets 188 Hz gyro / 184 Hz accel at 1 kHz) puts it in
the chain. It attenuates the blade pass (134 Hz: 0.9x, 268 Hz: about 0.4x at
188 Hz) before the decimation aliases it, and delays the signal by about 2 ms.

Defaults: MPU-6000 class (the paper's era) after a ground calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check

# Per-run state vector layout (see `imu_init_state`).
S_GYRO_MAT = slice(0, 9)  # (1 + s) M, row-major
S_ACCEL_MAT = slice(9, 18)
S_GYRO_B0 = slice(18, 21)
S_ACCEL_B0 = slice(21, 24)
S_GYRO_KT = slice(24, 27)
S_ACCEL_KT = slice(27, 30)
S_GYRO_GM = slice(30, 33)
S_ACCEL_GM = slice(33, 36)
S_GYRO_RW = slice(36, 39)
S_ACCEL_RW = slice(39, 42)
N_STATE = 42
#: Standard normals used per sample: 6 white, 6 Gauss-Markov drives, 6 random-walk drives.
N_NOISE = 18

# Parameter layout (see `imu_params`).
P_DT, P_SIG_G, P_SIG_A, P_PHI_G, P_GM_G, P_PHI_A, P_GM_A, P_RW_G, P_RW_A = 0, 1, 2, 3, 4, 5, 6, 7, 8
P_T0, P_TAMB, P_TRISE, P_TTAU, P_RANGE_G, P_RANGE_A = 9, 10, 11, 12, 13, 14
P_VIB_ON, P_VIB_G, P_VIB_A, P_VIB_HARMONIC, P_VIB_REF = 15, 16, 17, 18, 19
P_VIB_AXES_G, P_VIB_AXES_A = slice(20, 23), slice(23, 26)  # per-axis weights
P_DLPF_ON = 26
P_DLPF_G, P_DLPF_A = slice(27, 32), slice(32, 37)  # biquads b0, b1, b2, a1, a2
N_PARAMS = 37
#: Vibration state: the four rotors' angles, rad, then the DLPF's two delay
#: states per axis (gyro x y z, accel x y z).
N_VIB_STATE = 4 + 12
#: Fixed phase of each rotor's shake on each axis (rotor-major), rad: a property
#: of the frame, not random, so turning vibration on draws no noise.
VIB_PHASE = np.array([(2.399963 * (3 * r + j)) % (2.0 * math.pi) for r in range(4) for j in range(3)])


@dataclass(frozen=True, slots=True)
class ImuConfig:
    """IMU error model; all sigmas are 1-sigma, per axis.

    Attributes:
        rate_hz: output rate (the physics rate must be a multiple of it).
        gyro_noise_density_rad_s_sqrt_hz: gyro white noise density N_g.
        gyro_bias_turn_on_std_rad_s: turn-on bias, drawn once.
        gyro_bias_gm_std_rad_s, gyro_bias_gm_tau_s: in-run Gauss-Markov bias.
        gyro_bias_rw_rad_s2_sqrt_hz: rate random walk K_g.
        gyro_temp_coeff_std_rad_s_per_c: temperature coefficient k_T, drawn once.
        gyro_scale_std: scale-factor error s.
        gyro_misalignment_std: off-diagonal cross-axis terms of M.
        gyro_range_rad_s: saturation.
        accel_*: the same for the accelerometer (m/s^2 units; RW in m/s^3/sqrt(Hz)).
        temp_ambient_c: temperature at power-on.
        temp_warmup_rise_c, temp_warmup_tau_s: warm-up rise and its time constant.
        temp_calibration_c: T_0, the temperature the biases were calibrated at.
        vibration_gyro_rad_s, vibration_accel_mps2: each rotor's blade-pass shake,
            amplitude per axis at vibration_ref_rotor_rad_s (0: no vibration).
        vibration_harmonic_ratio: second-harmonic amplitude / blade-pass amplitude.
        vibration_ref_rotor_rad_s: rotor speed of those amplitudes (hover), rad/s.
        vibration_axes_gyro, vibration_axes_accel: per-axis (FRD) weights of the shake.
        gyro_dlpf_hz, accel_dlpf_hz: the sensor's digital low-pass cutoff (0: none).
        internal_rate_hz: the sensor's internal (ADC) rate the DLPF runs at; the world's
            physics rate must equal it when a DLPF is on.
    """

    rate_hz: float = 250.0
    gyro_noise_density_rad_s_sqrt_hz: float = 8.7e-5
    gyro_bias_turn_on_std_rad_s: float = 8.7e-3
    gyro_bias_gm_std_rad_s: float = 5.0e-5
    gyro_bias_gm_tau_s: float = 300.0
    gyro_bias_rw_rad_s2_sqrt_hz: float = 5.0e-6
    gyro_temp_coeff_std_rad_s_per_c: float = 5.2e-4
    gyro_scale_std: float = 0.005
    gyro_misalignment_std: float = 0.002
    gyro_range_rad_s: float = 34.9
    accel_noise_density_mps2_sqrt_hz: float = 3.9e-3
    accel_bias_turn_on_std_mps2: float = 0.05
    accel_bias_gm_std_mps2: float = 2.0e-3
    accel_bias_gm_tau_s: float = 300.0
    accel_bias_rw_mps3_sqrt_hz: float = 1.0e-4
    accel_temp_coeff_std_mps2_per_c: float = 1.0e-3
    accel_scale_std: float = 0.005
    accel_misalignment_std: float = 0.002
    accel_range_mps2: float = 78.5
    temp_ambient_c: float = 25.0
    temp_warmup_rise_c: float = 20.0
    temp_warmup_tau_s: float = 180.0
    temp_calibration_c: float = 25.0
    vibration_gyro_rad_s: float = 0.0
    vibration_accel_mps2: float = 0.0
    vibration_harmonic_ratio: float = 0.5
    vibration_ref_rotor_rad_s: float = 420.0
    vibration_axes_gyro: tuple[float, float, float] = (1.0, 1.0, 0.5)
    vibration_axes_accel: tuple[float, float, float] = (0.6, 0.6, 1.0)
    gyro_dlpf_hz: float = 0.0
    accel_dlpf_hz: float = 0.0
    internal_rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        check(self.rate_hz > 0.0, "rate_hz", f"must be > 0, got {self.rate_hz}")
        for name in (
            "gyro_noise_density_rad_s_sqrt_hz",
            "gyro_bias_turn_on_std_rad_s",
            "gyro_bias_gm_std_rad_s",
            "gyro_bias_rw_rad_s2_sqrt_hz",
            "gyro_temp_coeff_std_rad_s_per_c",
            "gyro_scale_std",
            "gyro_misalignment_std",
            "accel_noise_density_mps2_sqrt_hz",
            "accel_bias_turn_on_std_mps2",
            "accel_bias_gm_std_mps2",
            "accel_bias_rw_mps3_sqrt_hz",
            "accel_temp_coeff_std_mps2_per_c",
            "accel_scale_std",
            "accel_misalignment_std",
            "vibration_gyro_rad_s",
            "vibration_accel_mps2",
            "vibration_harmonic_ratio",
            "gyro_dlpf_hz",
            "accel_dlpf_hz",
        ):
            check(getattr(self, name) >= 0.0, name, f"must be >= 0, got {getattr(self, name)}")
        for name in (
            "gyro_bias_gm_tau_s",
            "accel_bias_gm_tau_s",
            "temp_warmup_tau_s",
            "gyro_range_rad_s",
            "accel_range_mps2",
            "vibration_ref_rotor_rad_s",
            "internal_rate_hz",
        ):
            check(getattr(self, name) > 0.0, name, f"must be > 0, got {getattr(self, name)}")
        for name in ("gyro_dlpf_hz", "accel_dlpf_hz"):
            cutoff = getattr(self, name)
            check(cutoff < 0.45 * self.internal_rate_hz, name,
                  f"must be below 0.45 x internal_rate_hz ({self.internal_rate_hz} Hz), got {cutoff}")  # fmt: skip

    @property
    def dlpf(self) -> bool:
        """Whether a digital low-pass is on."""
        return self.gyro_dlpf_hz > 0.0 or self.accel_dlpf_hz > 0.0

    @property
    def gyro_noise_std_rad_s(self) -> float:
        """Discrete white-noise sigma per sample, sigma_d = N sqrt(f_s), rad/s."""
        return self.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(self.rate_hz)

    @property
    def accel_noise_std_mps2(self) -> float:
        """Discrete white-noise sigma per sample, m/s^2."""
        return self.accel_noise_density_mps2_sqrt_hz * math.sqrt(self.rate_hz)


def imu_params(cfg: ImuConfig) -> np.ndarray:
    """Pack the per-sample constants for `imu_measure`."""
    dt = 1.0 / cfg.rate_hz
    p = np.zeros(N_PARAMS)
    p[P_DT] = dt
    p[P_SIG_G] = cfg.gyro_noise_std_rad_s
    p[P_SIG_A] = cfg.accel_noise_std_mps2
    p[P_PHI_G] = math.exp(-dt / cfg.gyro_bias_gm_tau_s)
    p[P_GM_G] = cfg.gyro_bias_gm_std_rad_s * math.sqrt(1.0 - p[P_PHI_G] ** 2)
    p[P_PHI_A] = math.exp(-dt / cfg.accel_bias_gm_tau_s)
    p[P_GM_A] = cfg.accel_bias_gm_std_mps2 * math.sqrt(1.0 - p[P_PHI_A] ** 2)
    p[P_RW_G] = cfg.gyro_bias_rw_rad_s2_sqrt_hz * math.sqrt(dt)
    p[P_RW_A] = cfg.accel_bias_rw_mps3_sqrt_hz * math.sqrt(dt)
    p[P_T0] = cfg.temp_calibration_c
    p[P_TAMB] = cfg.temp_ambient_c
    p[P_TRISE] = cfg.temp_warmup_rise_c
    p[P_TTAU] = cfg.temp_warmup_tau_s
    p[P_RANGE_G] = cfg.gyro_range_rad_s
    p[P_RANGE_A] = cfg.accel_range_mps2
    p[P_VIB_ON] = 1.0 if cfg.vibration_gyro_rad_s > 0.0 or cfg.vibration_accel_mps2 > 0.0 or cfg.dlpf else 0.0
    p[P_VIB_G] = cfg.vibration_gyro_rad_s
    p[P_VIB_A] = cfg.vibration_accel_mps2
    p[P_VIB_HARMONIC] = cfg.vibration_harmonic_ratio
    p[P_VIB_REF] = cfg.vibration_ref_rotor_rad_s
    p[P_VIB_AXES_G] = cfg.vibration_axes_gyro
    p[P_VIB_AXES_A] = cfg.vibration_axes_accel
    p[P_DLPF_ON] = 1.0 if cfg.dlpf else 0.0
    p[P_DLPF_G] = butterworth2(cfg.gyro_dlpf_hz, cfg.internal_rate_hz)
    p[P_DLPF_A] = butterworth2(cfg.accel_dlpf_hz, cfg.internal_rate_hz)
    return p


def butterworth2(cutoff_hz: float, rate_hz: float) -> tuple[float, float, float, float, float]:
    """Second-order Butterworth low-pass (bilinear, prewarped): (b0, b1, b2, a1, a2); a pass-through at 0 Hz cutoff."""
    if cutoff_hz <= 0.0:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    k = math.tan(math.pi * cutoff_hz / rate_hz)
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    b0 = k * k * norm
    return b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm


def dlpf_settle(vib_state: np.ndarray, p: np.ndarray, omega: np.ndarray, force: np.ndarray) -> None:
    """Start the DLPF at rest on the truth (omega, force), so the first samples carry no start-up transient."""
    for j in range(3):
        for c, u, i in ((p[P_DLPF_G], omega[j], 4 + 2 * j), (p[P_DLPF_A], force[j], 10 + 2 * j)):
            vib_state[i + 1] = (c[2] - c[4]) * u
            vib_state[i] = (c[1] - c[3]) * u + vib_state[i + 1]


@numba.njit(cache=True, error_model="numpy")
def _biquad(u: float, c: np.ndarray, z: np.ndarray, i: int) -> float:
    """One sample of the biquad c (b0, b1, b2, a1, a2), transposed direct form II, delay states z[i], z[i + 1]."""
    y = c[0] * u + z[i]
    z[i] = c[1] * u - c[3] * y + z[i + 1]
    z[i + 1] = c[2] * u - c[4] * y
    return y


def _scale_misalignment(rng: np.random.Generator, scale_std: float, misalignment_std: float) -> np.ndarray:
    m = np.eye(3) + misalignment_std * rng.standard_normal((3, 3)) * (1.0 - np.eye(3))
    return (np.diag(1.0 + scale_std * rng.standard_normal(3)) @ m).ravel()


def imu_init_state(cfg: ImuConfig, rng: np.random.Generator) -> np.ndarray:
    """Draw the per-run errors (and the stationary Gauss-Markov bias) from ``rng``."""
    s = np.zeros(N_STATE)
    s[S_GYRO_MAT] = _scale_misalignment(rng, cfg.gyro_scale_std, cfg.gyro_misalignment_std)
    s[S_ACCEL_MAT] = _scale_misalignment(rng, cfg.accel_scale_std, cfg.accel_misalignment_std)
    s[S_GYRO_B0] = cfg.gyro_bias_turn_on_std_rad_s * rng.standard_normal(3)
    s[S_ACCEL_B0] = cfg.accel_bias_turn_on_std_mps2 * rng.standard_normal(3)
    s[S_GYRO_KT] = cfg.gyro_temp_coeff_std_rad_s_per_c * rng.standard_normal(3)
    s[S_ACCEL_KT] = cfg.accel_temp_coeff_std_mps2_per_c * rng.standard_normal(3)
    s[S_GYRO_GM] = cfg.gyro_bias_gm_std_rad_s * rng.standard_normal(3)
    s[S_ACCEL_GM] = cfg.accel_bias_gm_std_mps2 * rng.standard_normal(3)
    return s


@numba.njit(cache=True, error_model="numpy")
def imu_temperature_c(t_s: float, p: np.ndarray) -> float:
    """Sensor temperature during warm-up, deg C."""
    return p[P_TAMB] + p[P_TRISE] * (1.0 - math.exp(-t_s / p[P_TTAU]))


@numba.njit(cache=True, error_model="numpy")
def imu_bias(s: np.ndarray, p: np.ndarray, temp_c: float, gyro_out: np.ndarray, accel_out: np.ndarray) -> None:
    """Current total additive bias (turn-on + GM + RW + temperature), gyro rad/s and accel m/s^2."""
    dtemp = temp_c - p[P_T0]
    for i in range(3):
        gyro_out[i] = s[18 + i] + s[30 + i] + s[36 + i] + s[24 + i] * dtemp
        accel_out[i] = s[21 + i] + s[33 + i] + s[39 + i] + s[27 + i] * dtemp


@numba.njit(cache=True, error_model="numpy")
def imu_measure(
    omega_mean: np.ndarray,
    f_mean: np.ndarray,
    temp_c: float,
    s: np.ndarray,
    p: np.ndarray,
    xi: np.ndarray,
    gyro_out: np.ndarray,
    accel_out: np.ndarray,
) -> None:
    """One IMU sample from the window-mean truth, then step the in-run biases.

    Args:
        omega_mean: mean body rate over the window, FRD, rad/s (3,).
        f_mean: mean specific force over the window, FRD, m/s^2 (3,).
        temp_c: sensor temperature, deg C.
        s: per-run state (`imu_init_state`), in-run biases advanced in place.
        p: `imu_params`.
        xi: N_NOISE standard normals.
        gyro_out, accel_out: outputs (3,).
    """
    bg = np.empty(3)
    ba = np.empty(3)
    imu_bias(s, p, temp_c, bg, ba)
    for i in range(3):
        g = s[3 * i] * omega_mean[0] + s[3 * i + 1] * omega_mean[1] + s[3 * i + 2] * omega_mean[2]
        a = s[9 + 3 * i] * f_mean[0] + s[9 + 3 * i + 1] * f_mean[1] + s[9 + 3 * i + 2] * f_mean[2]
        g += bg[i] + p[P_SIG_G] * xi[i]
        a += ba[i] + p[P_SIG_A] * xi[3 + i]
        gyro_out[i] = min(max(g, -p[P_RANGE_G]), p[P_RANGE_G])
        accel_out[i] = min(max(a, -p[P_RANGE_A]), p[P_RANGE_A])
    for i in range(3):
        s[30 + i] = p[P_PHI_G] * s[30 + i] + p[P_GM_G] * xi[6 + i]
        s[33 + i] = p[P_PHI_A] * s[33 + i] + p[P_GM_A] * xi[9 + i]
        s[36 + i] += p[P_RW_G] * xi[12 + i]
        s[39 + i] += p[P_RW_A] * xi[15 + i]


@numba.njit(cache=True, error_model="numpy")
def imu_vibrate(
    rotor_rad_s: np.ndarray,
    dt_s: float,
    angle: np.ndarray,
    p: np.ndarray,
    omega: np.ndarray,
    force: np.ndarray,
    gyro_sum: np.ndarray,
    accel_sum: np.ndarray,
) -> None:
    """One physics step of the shaking, clipped sensor: add truth + vibration to the window sums.

    Args:
        rotor_rad_s: the four rotor speeds, rad/s.
        dt_s: physics step, s.
        angle: the rotors' angles, then the DLPF states (N_VIB_STATE), advanced in place.
        p: `imu_params` (vibration on).
        omega, force: true body rate (rad/s) and specific force (m/s^2), FRD (3,).
        gyro_sum, accel_sum: the integrate-and-dump sums (3,), added to.
    """
    two_pi = 2.0 * math.pi
    for r in range(4):
        angle[r] = (angle[r] + rotor_rad_s[r] * dt_s) % two_pi
    h = p[P_VIB_HARMONIC]
    for j in range(3):
        shake = 0.0
        for r in range(4):
            s = rotor_rad_s[r] / p[P_VIB_REF]
            th = 2.0 * angle[r] + VIB_PHASE[3 * r + j]  # two blades: twice a turn
            shake += s * s * (math.sin(th) + h * math.sin(2.0 * th + VIB_PHASE[11 - 3 * r - j]))
        g = min(max(omega[j] + p[P_VIB_G] * p[20 + j] * shake, -p[P_RANGE_G]), p[P_RANGE_G])
        a = min(max(force[j] + p[P_VIB_A] * p[23 + j] * shake, -p[P_RANGE_A]), p[P_RANGE_A])
        if p[P_DLPF_ON] != 0.0:  # the filter's output register saturates too (its overshoot)
            g = min(max(_biquad(g, p[P_DLPF_G], angle, 4 + 2 * j), -p[P_RANGE_G]), p[P_RANGE_G])
            a = min(max(_biquad(a, p[P_DLPF_A], angle, 10 + 2 * j), -p[P_RANGE_A]), p[P_RANGE_A])
        gyro_sum[j] += g
        accel_sum[j] += a


@numba.njit(cache=True, error_model="numpy")
def _static_series(s: np.ndarray, p: np.ndarray, temp_c: float, xi: np.ndarray, gyro: np.ndarray, accel: np.ndarray):
    zero = np.zeros(3)
    for k in range(xi.shape[0]):
        imu_measure(zero, zero, temp_c, s, p, xi[k], gyro[k], accel[k])


def static_error_series(
    cfg: ImuConfig, n_samples: int, rng: np.random.Generator, temp_c: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The IMU output for zero truth input: its errors alone, through `imu_measure`.

    For noise statistics (Allan deviation) without running the physics; noise is
    drawn in blocks. The temperature is held at ``temp_c`` (default: T_0).

    Returns:
        (gyro_rad_s, accel_mps2), each of shape (n_samples, 3).
    """
    s = imu_init_state(cfg, rng)
    p = imu_params(cfg)
    gyro = np.empty((n_samples, 3))
    accel = np.empty((n_samples, 3))
    block = 1 << 16
    for start in range(0, n_samples, block):
        stop = min(start + block, n_samples)
        xi = rng.standard_normal((stop - start, N_NOISE))
        _static_series(
            s, p, cfg.temp_calibration_c if temp_c is None else temp_c, xi, gyro[start:stop], accel[start:stop]
        )
    return gyro, accel
