"""Noise profiles: the filter's sensor and noise figures as an editable TOML file.

A profile is to this filter what EKF2's ``EKF2_*_NOISE`` parameters are to PX4:
the figures that say how far to trust each sensor. Each key is a `NavConfig`
field (units in its name); a profile sets only the keys it lists and every
other field keeps its `NavConfig` default. Two ship with the package, in
``nav/profiles/``:

- ``sim``: the simulator's figures, today's `NavConfig` defaults (the
  simulated flight computer runs exactly these);
- ``real``: PX4-default-like figures for a real, vibrating airframe.

``auto`` picks one from an IMU's vibration level (`choose`), and
`from_autopilot` maps an autopilot's own noise parameters (PX4 EKF2, ArduPilot
EKF / EKF2 / EKF3) onto the same fields, so any program that runs the filter
(``vehicle-sim replay``, the companion) configures it the same way. Nothing
here knows about logs.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from vehicle_sim.files import MAX_SETTINGS_BYTES, UnreadableFile, check_structure, read_text
from vehicle_sim.nav.config import NavConfig

PROFILES_DIR = Path(__file__).with_name("profiles")
#: The profiles shipped with the package, by name.
BUILTIN = ("sim", "real")
#: Fields a profile may not set: they come from where the vehicle is, not from tuning.
_NOT_TUNING = frozenset({"field_date", "declination_default_rad"})
_FIELDS = {f.name: f for f in dataclasses.fields(NavConfig) if f.name not in _NOT_TUNING}
_DEFAULTS = NavConfig()

#: PX4 EKF2 and ArduPilot's EKFs predict at 100 Hz; their process-noise parameters
#: are the standard deviation of a rate (or specific force) over one such step, so
#: the density this filter uses is that figure times sqrt(period).
AUTOPILOT_FILTER_PERIOD_S = 0.01
_PER_STEP = math.sqrt(AUTOPILOT_FILTER_PERIOD_S)

#: field -> (scale, parameter names by family). Families: PX4 EKF2, ArduPilot EKF3,
#: EKF2 and the legacy EKF (EKF1). Only figures whose meaning matches the field's
#: are mapped (EKF1's bias process noises are per-step variances of another form).
_AUTOPILOT_NAMES: dict[str, tuple[float, dict[str, str]]] = {
    "gyro_noise_rad_s_rthz": (_PER_STEP, {
        "px4": "EKF2_GYR_NOISE", "ek3": "EK3_GYRO_P_NSE", "ek2": "EK2_GYRO_P_NSE", "ekf": "EKF_GYRO_PNOISE"}),
    "accel_noise_mps2_rthz": (_PER_STEP, {
        "px4": "EKF2_ACC_NOISE", "ek3": "EK3_ACC_P_NSE", "ek2": "EK2_ACC_P_NSE", "ekf": "EKF_ACC_PNOISE"}),
    "gyro_bias_rw_rad_s2_rthz": (_PER_STEP, {
        "px4": "EKF2_GYR_B_NOISE", "ek3": "EK3_GBIAS_P_NSE", "ek2": "EK2_GBIAS_P_NSE"}),
    "accel_bias_rw_mps3_rthz": (_PER_STEP, {
        "px4": "EKF2_ACC_B_NOISE", "ek3": "EK3_ABIAS_P_NSE", "ek2": "EK2_ABIAS_P_NSE"}),
    "mag_noise_gauss": (1.0, {
        "px4": "EKF2_MAG_NOISE", "ek3": "EK3_MAG_M_NSE", "ek2": "EK2_MAG_M_NSE", "ekf": "EKF_MAG_NOISE"}),
    "heading_noise_rad": (1.0, {"px4": "EKF2_HEAD_NOISE", "ek3": "EK3_YAW_M_NSE", "ek2": "EK2_YAW_M_NSE"}),
    "baro_noise_m": (1.0, {
        "px4": "EKF2_BARO_NOISE", "ek3": "EK3_ALT_M_NSE", "ek2": "EK2_ALT_M_NSE", "ekf": "EKF_ALT_NOISE"}),
    "gps_pos_noise_min_m": (1.0, {
        "px4": "EKF2_GPS_P_NOISE", "ek3": "EK3_POSNE_M_NSE", "ek2": "EK2_POSNE_M_NSE", "ekf": "EKF_POSNE_NOISE"}),
    "gps_vel_noise_min_mps": (1.0, {
        "px4": "EKF2_GPS_V_NOISE", "ek3": "EK3_VELNE_M_NSE", "ek2": "EK2_VELNE_M_NSE", "ekf": "EKF_VELNE_NOISE"}),
}

#: `choose` picks ``real`` above this accelerometer noise density, m/s^2/sqrt(Hz):
#: twice a MEMS accelerometer's own (the simulated IMU's 3.9e-3, docs/sensors-and-vehicle.md
#: 4.2); a flying airframe's vibration is more (measured: PX4 SITL 0.0012, the three
#: real ArduCopter flights 0.017-0.36).
VIBRATION_REAL_MPS2_RTHZ = 0.008
#: Window over which `vibration_mps2_rthz` measures the noise, s.
VIBRATION_WINDOW_S = 1.0


class ProfileError(Exception):
    """A profile that cannot be used; the message names the file and the key."""


@dataclass(frozen=True, slots=True)
class Profile:
    """A named set of `NavConfig` figures.

    Attributes:
        name: ``sim``, ``real`` or the file's stem.
        source: the file it was read from.
        description: the file's own one-line description.
        values: field name -> value, only the fields the file sets.
    """

    name: str
    source: str
    description: str
    values: Mapping[str, float | int | str | bool]

    def config(self, **overrides) -> NavConfig:
        """`NavConfig` with this profile's figures, then `overrides` (e.g. from the vehicle's position)."""
        return dataclasses.replace(_DEFAULTS, **{**self.values, **overrides})


def load(name_or_path: str | Path) -> Profile:
    """Read a built-in profile (``sim``, ``real``) or a profile file.

    Raises:
        ProfileError: no such profile or file, bad TOML, an unknown key, a value
            of the wrong type or out of range; the message names it.
    """
    if str(name_or_path) in BUILTIN:
        path, name = PROFILES_DIR / f"{name_or_path}.toml", str(name_or_path)
    else:
        path = Path(name_or_path)
        name = path.stem
    try:
        text = read_text(path, MAX_SETTINGS_BYTES)
        check_structure(text, str(path), "toml")
    except FileNotFoundError:
        known = ", ".join(BUILTIN)
        raise ProfileError(f"profile {name_or_path}: no such profile ({known}) or file") from None
    except OSError as exc:
        raise ProfileError(f"profile {path}: cannot read it ({exc})") from None
    except UnreadableFile as exc:
        raise ProfileError(f"profile {exc}") from None
    return parse(text, name, str(path))


def parse(text: str, name: str, source: str) -> Profile:
    """Validate a profile's TOML text (see `load`); `source` names it in errors."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"profile {source}: not valid TOML ({exc})") from None
    description = doc.pop("description", "")
    if not isinstance(description, str):
        raise ProfileError(f"profile {source}: description must be a string")
    values: dict[str, float | int | str | bool] = {}
    for key, value in doc.items():
        # keys may sit at the top level or one table deep ([imu], [gps], ...): tables only group
        items = value.items() if isinstance(value, dict) else [(key, value)]
        for field, v in items:
            where = f"{key}.{field}" if isinstance(value, dict) else field
            if field in values:
                raise ProfileError(f"profile {source}: {where} is set twice")
            values[field] = _checked(source, where, field, v)
    try:
        dataclasses.replace(_DEFAULTS, **values)
    except ValueError as exc:
        raise ProfileError(f"profile {source}: {str(exc).removeprefix('NavConfig.')}") from None
    return Profile(name, source, description, MappingProxyType(values))


def _checked(source: str, where: str, field: str, value: object) -> float | int | str | bool:
    spec = _FIELDS.get(field)
    if spec is None:
        hint = " (set by the vehicle's position, not a profile)" if field in _NOT_TUNING else ""
        raise ProfileError(f"profile {source}: unknown key {where}{hint}")
    kind = type(getattr(_DEFAULTS, field))
    ok = (
        isinstance(value, bool) if kind is bool
        else isinstance(value, (int, float)) and not isinstance(value, bool) if kind is float
        else isinstance(value, kind) and not isinstance(value, bool)
    )
    if not ok:
        raise ProfileError(f"profile {source}: {where} must be a {kind.__name__}, got {value!r}")
    return float(value) if kind is float else value


def family(params: Mapping[str, float]) -> str | None:
    """Which autopilot filter a parameter table configures: px4, ek3, ek2, ekf (EKF1) or None."""
    names = set(params)
    if any(n.startswith("EKF2_") for n in names):
        return "px4"
    ek_type = params.get("AHRS_EKF_TYPE")
    has = {fam: any(n.startswith(prefix) for n in names)
           for fam, prefix in (("ek3", "EK3_"), ("ek2", "EK2_"), ("ekf", "EKF_"))}
    if ek_type == 2.0 and has["ek2"]:
        return "ek2"
    return next((fam for fam in ("ek3", "ek2", "ekf") if has[fam]), None)


def from_autopilot(params: Mapping[str, float]) -> dict[str, tuple[float, str]]:
    """The autopilot's own noise figures as `NavConfig` fields.

    Args:
        params: the autopilot's parameters, name -> value.

    Returns:
        field -> (value, the parameter it came from), for every mapped
        parameter the table holds with a finite positive value.
    """
    fam = family(params)
    out: dict[str, tuple[float, str]] = {}
    if fam is None:
        return out
    for field, (scale, names) in _AUTOPILOT_NAMES.items():
        name = names.get(fam)
        value = params.get(name) if name else None
        if value is not None and math.isfinite(value) and value > 0.0:
            out[field] = (float(value) * scale, name)
    return out


def vibration_mps2_rthz(accel_mps2: np.ndarray, dt_s: float) -> float:
    """An IMU's accelerometer noise density in its noisier moments, m/s^2/sqrt(Hz).

    Sample-to-sample differences cancel manoeuvres and keep the white part,
    where a running airframe's vibration shows; their spread in each
    `VIBRATION_WINDOW_S` window, as a density, and the 90th percentile over
    the windows (a log spends much of its time on the ground, motors off).

    Args:
        accel_mps2: specific force, shape (N, 3).
        dt_s: the sampling period, s.

    Returns:
        The density; 0 with less than one window of samples.
    """
    d = np.diff(np.asarray(accel_mps2, dtype=float), axis=0)
    n = max(2, int(round(VIBRATION_WINDOW_S / dt_s)))
    k = d.shape[0] // n
    if k == 0:
        return 0.0
    windows = d[: k * n].reshape(k, n, 3)
    sigma = np.sqrt(np.mean(np.var(windows, axis=1), axis=1) / 2.0)  # per-sample white std
    return float(np.percentile(sigma, 90.0) * math.sqrt(dt_s))


def choose(vibration: float) -> tuple[str, str]:
    """``auto``: the built-in profile for a measured vibration level, and why.

    Args:
        vibration: accelerometer noise density (`vibration_mps2_rthz`), m/s^2/sqrt(Hz).

    Returns:
        (profile name, one-line reason).
    """
    name = "real" if vibration > VIBRATION_REAL_MPS2_RTHZ else "sim"
    side = "above" if name == "real" else "at most"
    return name, (f"auto: vibration {vibration:.4f} m/s^2/sqrt(Hz), {side} the"
                  f" {VIBRATION_REAL_MPS2_RTHZ} of a quiet IMU")
