"""The vehicle parameter table: one list that control, autopilot, estimator and PARAM service read.

Each entry is (name, type, default, min, max, unit, description) plus, where they
apply, the enum `values`, `bitmask` bits, `decimals` shown and a `long_description`:
the PARAM service and the metadata the vehicle serves over FTP
(`vehicle_sim/mavlink/metadata.py`) both read this table. Names follow PX4
where PX4 has a parameter for the same thing (so QGC, MAVProxy and MAVSDK find
them, e.g. ``MIS_TAKEOFF_ALT``, ``NAV_ACC_RAD``); the defaults are this vehicle's
and the paper's, not PX4's (``NAV_ACC_RAD`` is the paper's 3 m, not PX4's 10).
Controller gains are in physical units (s^-1, s^-2), so where PX4's gain is
normalised differently the name is our own (``MC_RATE_RP_P``). The estimator's
own tuning sits under the ``CDKF_`` prefix.

REAL32 values are stored rounded to float32, so what PARAM_VALUE echoes equals
what PARAM_SET sent; INT32 values must be integral. `ParamStore.version` rises
on every change so the flight computer knows when to reload its gains.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

import numpy as np

from vehicle_sim.files import MAX_SETTINGS_BYTES, check_structure, read_text
from vehicle_sim.nav.config import NavConfig


class ParamType(IntEnum):
    """MAV_PARAM_TYPE of a parameter (PX4 uses only these two)."""

    INT32 = 6
    REAL32 = 9


@dataclass(frozen=True, slots=True)
class Param:
    """One row of the table.

    Attributes:
        name: parameter id, at most 16 characters.
        type: INT32 or REAL32.
        default, min, max: default value and inclusive range.
        unit: unit string ("" when dimensionless or an enum).
        description: one line (PX4's ``shortDesc``).
        values: (value, meaning) of each allowed value of an enum parameter.
        bitmask: (bit index, meaning) of each bit of a bitmask parameter.
        long_description: what a user needs beyond the one line ("" when nothing).
    """

    name: str
    type: ParamType
    default: float
    min: float
    max: float
    unit: str
    description: str
    values: tuple[tuple[int, str], ...] = ()
    bitmask: tuple[tuple[int, str], ...] = ()
    long_description: str = ""

    @property
    def decimals(self) -> int:
        """Decimal places a ground station shows (PX4's ``decimalPlaces``): 0 for INT32; for
        REAL32 enough that the smallest non-zero of default and min shows two significant
        digits (``CDKF_GYR_NOISE``'s 1e-6 needs 7), at least 2."""
        if self.type == ParamType.INT32:
            return 0
        small = [abs(v) for v in (self.default, self.min) if v != 0.0]
        if not small:
            return 2
        return max(2, 1 - math.floor(math.log10(min(small))))


_I, _F = ParamType.INT32, ParamType.REAL32
_NAV = NavConfig()

#: CDKF_* parameter -> the `NavConfig` field it sets.
NAV_CONFIG_FIELDS: dict[str, str] = {
    "CDKF_GYR_NOISE": "gyro_noise_rad_s_rthz",
    "CDKF_ACC_NOISE": "accel_noise_mps2_rthz",
    "CDKF_GYR_B_NOISE": "gyro_bias_rw_rad_s2_rthz",
    "CDKF_ACC_B_NOISE": "accel_bias_rw_mps3_rthz",
    "CDKF_GPS_P_NOISE": "gps_pos_noise_min_m",
    "CDKF_GPS_V_NOISE": "gps_vel_noise_min_mps",
    "CDKF_GPS_P_GATE": "gps_pos_gate_sigma",
    "CDKF_GPS_V_GATE": "gps_vel_gate_sigma",
    "CDKF_GPS_DLY_ON": "gps_delay_compensation",
    "CDKF_BARO_NOISE": "baro_noise_m",
    "CDKF_BARO_GATE": "baro_gate_sigma",
    "CDKF_MAG_NOISE": "mag_noise_gauss",
    "CDKF_MAG_GATE": "mag_gate_sigma",
    "CDKF_HDG_NOISE": "heading_noise_rad",
    "CDKF_FLOW_N_MIN": "flow_noise_min_rad_s",
    "CDKF_FLOW_N_MAX": "flow_noise_max_rad_s",
    "CDKF_FLOW_GATE": "flow_gate_sigma",
}

#: The table, in PARAM_VALUE index order (stable: only append).
PARAMS: tuple[Param, ...] = (
    # --- system identity (what QGC expects to find) ---
    Param("MAV_SYS_ID", _I, 1, 1, 250, "", "MAVLink system id"),
    Param("MAV_TYPE", _I, 2, 0, 30, "", "MAV_TYPE (2 = quadrotor)"),
    Param("SYS_AUTOSTART", _I, 4001, 0, 9_999_999, "", "airframe id (4001 generic quad X)"),
    # --- takeoff, landing, mission ---
    Param("MIS_TAKEOFF_ALT", _F, 5.0, 0.5, 100.0, "m", "takeoff altitude above home"),
    Param(
        "NAV_ACC_RAD", _F, 3.0, 0.05, 200.0, "m", "default acceptance radius (paper: 3 m)",
        long_description="A waypoint counts as reached inside this horizontal distance, unless "
        "the item carries its own acceptance radius (param2 of NAV_WAYPOINT).",
    ),
    Param("NAV_MC_ALT_RAD", _F, 1.0, 0.05, 200.0, "m", "altitude acceptance for a waypoint"),
    Param(
        "MIS_RTL_AFTER", _I, 0, 0, 1, "", "what the vehicle does after the last mission item",
        values=((0, "Hold at the last item"), (1, "Return to launch")),
    ),
    Param("MPC_TKO_SPEED", _F, 1.0, 0.2, 5.0, "m/s", "takeoff climb rate (paper: 1 m/s)"),
    Param("MPC_LAND_SPEED", _F, 0.5, 0.2, 2.0, "m/s", "landing descent rate (paper: 0.5 m/s)"),
    Param("COM_DISARM_LAND", _F, 2.0, -1.0, 20.0, "s", "auto-disarm after landing (-1 never)"),
    Param("COM_DISARM_PRFLT", _F, 10.0, -1.0, 60.0, "s", "auto-disarm if armed and no takeoff"),
    Param("RTL_RETURN_ALT", _F, 10.0, 0.0, 150.0, "m", "RTL climbs to at least this above home"),
    Param("RTL_LAND_DELAY", _F, 0.0, 0.0, 300.0, "s", "RTL hover above home before landing"),
    # --- speeds and limits (position controller) ---
    Param("MPC_XY_CRUISE", _F, 2.0, 0.5, 10.0, "m/s", "horizontal cruise speed in auto modes"),
    Param("MPC_XY_VEL_MAX", _F, 2.5, 0.5, 10.0, "m/s", "horizontal speed limit"),
    Param("MPC_Z_VEL_MAX_UP", _F, 1.0, 0.2, 5.0, "m/s", "climb rate limit"),
    Param("MPC_Z_VEL_MAX_DN", _F, 0.5, 0.2, 3.0, "m/s", "descent rate limit"),
    Param("MPC_ACC_HOR", _F, 2.0, 0.5, 10.0, "m/s^2", "horizontal acceleration of the setpoint"),
    Param("MPC_ACC_VERT", _F, 1.0, 0.2, 5.0, "m/s^2", "vertical acceleration of the setpoint"),
    Param("MPC_TILTMAX_AIR", _F, 35.0, 10.0, 60.0, "deg", "tilt limit"),
    Param("MPC_THR_MIN", _F, 0.1, 0.05, 0.5, "", "minimum collective thrust, fraction of max"),
    Param("MPC_THR_MAX", _F, 0.9, 0.5, 1.0, "", "maximum collective thrust, fraction of max"),
    Param("NAV_LOOKAHEAD", _F, 3.0, 0.5, 20.0, "m", "setpoint lead along a segment (paper: 3 m)"),
    # --- position / velocity gains (PX4 MPC_* in the same units) ---
    Param("MPC_XY_P", _F, 0.95, 0.0, 5.0, "1/s", "horizontal position P"),
    Param("MPC_Z_P", _F, 1.0, 0.0, 5.0, "1/s", "vertical position P"),
    Param("MPC_XY_POS_I", _F, 0.05, 0.0, 1.0, "1/s^2", "horizontal position I (paper)"),
    Param("MPC_Z_POS_I", _F, 0.05, 0.0, 1.0, "1/s^2", "vertical position I (paper)"),
    Param("MPC_XY_VEL_P_ACC", _F, 1.8, 0.0, 10.0, "1/s", "horizontal velocity P"),
    Param("MPC_XY_VEL_I_ACC", _F, 0.4, 0.0, 10.0, "1/s^2", "horizontal velocity I"),
    Param("MPC_XY_VEL_D_ACC", _F, 0.2, 0.0, 2.0, "", "horizontal velocity D"),
    Param("MPC_Z_VEL_P_ACC", _F, 4.0, 0.0, 20.0, "1/s", "vertical velocity P"),
    Param("MPC_Z_VEL_I_ACC", _F, 2.0, 0.0, 10.0, "1/s^2", "vertical velocity I"),
    Param("MPC_Z_VEL_D_ACC", _F, 0.0, 0.0, 2.0, "", "vertical velocity D"),
    # --- attitude and rate gains (physical units) ---
    Param("MC_ROLL_P", _F, 6.5, 0.0, 20.0, "1/s", "roll angle P"),
    Param("MC_PITCH_P", _F, 6.5, 0.0, 20.0, "1/s", "pitch angle P"),
    Param("MC_YAW_P", _F, 2.8, 0.0, 10.0, "1/s", "yaw angle P"),
    Param("MC_YAW_WEIGHT", _F, 0.4, 0.0, 1.0, "", "yaw priority against roll/pitch"),
    Param("MC_ATT_I", _F, 0.3, 0.0, 2.0, "1/s^2", "angle I (paper's angle PID), clamped"),
    Param("MC_ROLLRATE_MAX", _F, 220.0, 10.0, 1000.0, "deg/s", "roll rate limit"),
    Param("MC_PITCHRATE_MAX", _F, 220.0, 10.0, 1000.0, "deg/s", "pitch rate limit"),
    Param("MC_YAWRATE_MAX", _F, 200.0, 10.0, 1000.0, "deg/s", "yaw rate limit"),
    Param("MC_RATE_RP_P", _F, 20.0, 0.0, 100.0, "1/s", "roll/pitch rate P (torque = J*gain*err)"),
    Param("MC_RATE_RP_D", _F, 0.4, 0.0, 5.0, "", "roll/pitch rate D"),
    Param("MC_RATE_Y_P", _F, 4.0, 0.0, 50.0, "1/s", "yaw rate P"),
    Param("MC_RATE_Y_D", _F, 0.0, 0.0, 5.0, "", "yaw rate D"),
    Param("MC_RATE_D_LPF", _F, 30.0, 5.0, 120.0, "Hz", "low-pass on the rate derivative"),
    # --- failsafes ---
    Param("COM_DL_LOSS_T", _I, 10, 1, 300, "s", "GCS heartbeat silence that counts as link lost"),
    Param(
        "NAV_DLL_ACT", _I, 2, 0, 3, "", "action when the ground station link is lost",
        values=((0, "None"), (1, "Hold"), (2, "Return to launch"), (3, "Land")),
        long_description="Taken once no GCS heartbeat was heard for COM_DL_LOSS_T seconds.",
    ),
    Param("COM_POS_FS_DELAY", _I, 1, 1, 100, "s", "GPS silence before the GPS-lost failsafe"),
    Param("COM_GPS_LOSS_T", _F, 30.0, 0.0, 600.0, "s", "GPS lost: hold on flow+baro this long, land"),
    Param("COM_EST_FS_T", _F, 1.0, 0.0, 30.0, "s", "estimator unhealthy this long: land"),
    Param(
        "COM_ARM_WO_GPS", _I, 0, 0, 1, "", "allow arming without a 3D GPS fix",
        values=((0, "Disabled"), (1, "Enabled")),
    ),
    Param(
        "COM_LOW_BAT_ACT", _I, 3, 0, 3, "", "action at the critical battery level",
        values=((0, "Warning only"), (2, "Land"), (3, "Return to launch")),
        long_description="Below BAT_LOW_THR the vehicle warns; below BAT_CRIT_THR it takes this "
        "action; below BAT_EMERGEN_THR it lands whatever this says.",
    ),
    Param("BAT_LOW_THR", _F, 0.15, 0.12, 0.5, "", "low battery, remaining fraction (warn)"),
    Param("BAT_CRIT_THR", _F, 0.07, 0.05, 0.25, "", "critical battery: COM_LOW_BAT_ACT"),
    Param("BAT1_N_CELLS", _I, 4, 1, 14, "", "battery cells in series (BATTERY_STATUS cell voltages)"),
    Param("BAT_EMERGEN_THR", _F, 0.05, 0.03, 0.1, "", "emergency battery: land"),
    # --- estimator: EKF2_GPS_DELAY (PX4 name) and the SR-CDKF's own tuning (CDKF_*,
    # the fields of nav.config.NavConfig named in NAV_CONFIG_FIELDS; defaults are its) ---
    Param(
        "EKF2_GPS_DELAY", _F, 110.0, 0.0, 300.0, "ms",
        "nominal GPS delay (each fix's own delay comes from its PPS time)",
    ),
    Param("CDKF_GYR_NOISE", _F, _NAV.gyro_noise_rad_s_rthz, 1e-6, 0.1, "rad/s/rtHz", "gyro noise"),
    Param("CDKF_ACC_NOISE", _F, _NAV.accel_noise_mps2_rthz, 1e-5, 1.0, "m/s^2/rtHz", "accel noise"),
    Param("CDKF_GYR_B_NOISE", _F, _NAV.gyro_bias_rw_rad_s2_rthz, 0.0, 0.01, "rad/s^2/rtHz", "gyro bias walk"),
    Param("CDKF_ACC_B_NOISE", _F, _NAV.accel_bias_rw_mps3_rthz, 0.0, 0.1, "m/s^3/rtHz", "accel bias walk"),
    Param("CDKF_GPS_P_NOISE", _F, _NAV.gps_pos_noise_min_m, 0.01, 10.0, "m", "GPS position noise floor"),
    Param("CDKF_GPS_V_NOISE", _F, _NAV.gps_vel_noise_min_mps, 0.01, 5.0, "m/s", "GPS velocity noise floor"),
    Param("CDKF_GPS_P_GATE", _F, _NAV.gps_pos_gate_sigma, 1.0, 20.0, "SD", "GPS position gate"),
    Param("CDKF_GPS_V_GATE", _F, _NAV.gps_vel_gate_sigma, 1.0, 20.0, "SD", "GPS velocity gate"),
    Param(
        "CDKF_GPS_DLY_ON", _I, int(_NAV.gps_delay_compensation), 0, 1, "", "GPS delay compensation",
        values=((0, "Disabled"), (1, "Enabled")),
    ),
    Param("CDKF_BARO_NOISE", _F, _NAV.baro_noise_m, 0.01, 10.0, "m", "baro noise"),
    Param("CDKF_BARO_GATE", _F, _NAV.baro_gate_sigma, 1.0, 20.0, "SD", "baro gate"),
    Param("CDKF_MAG_NOISE", _F, _NAV.mag_noise_gauss, 1e-4, 1.0, "gauss", "magnetometer noise"),
    Param("CDKF_MAG_GATE", _F, _NAV.mag_gate_sigma, 1.0, 20.0, "SD", "magnetometer gate"),
    Param("CDKF_HDG_NOISE", _F, _NAV.heading_noise_rad, 1e-3, 1.0, "rad", "heading noise"),
    Param("CDKF_FLOW_N_MIN", _F, _NAV.flow_noise_min_rad_s, 0.01, 2.0, "rad/s", "flow noise, best"),
    Param("CDKF_FLOW_N_MAX", _F, _NAV.flow_noise_max_rad_s, 0.01, 5.0, "rad/s", "flow noise, worst"),
    Param("CDKF_FLOW_GATE", _F, _NAV.flow_gate_sigma, 1.0, 20.0, "SD", "optical flow gate"),
    # --- feasibility (appended: indices above are stable) ---
    Param(
        "MIS_DIST_1WP", _F, 900.0, 0.0, 10_000.0, "m",
        "refuse a first waypoint or a leg (or DO_REPOSITION) farther than this; 0 = no limit",
    ),
    Param("GF_MAX_VER_DIST", _F, 150.0, 10.0, 10_000.0, "m", "ceiling: highest point above home flown to"),
    # --- geofence (PX4 names and GF_ACTION values; appended) ---
    Param(
        "GF_ACTION", _I, 2, 0, 5, "",
        "geofence breach: 0 none, 1 warn, 2 hold, 3 return (RTL), 5 land (4, PX4's termination, lands)",
    ),
    Param("GF_MAX_HOR_DIST", _F, 0.0, 0.0, 10_000.0, "m", "farthest horizontal distance from home; 0 = no limit"),
)

_BY_NAME: dict[str, Param] = {p.name: p for p in PARAMS}
_INDEX: dict[str, int] = {p.name: i for i, p in enumerate(PARAMS)}


@dataclass(frozen=True, slots=True)
class SetResult:
    """Outcome of `ParamStore.set`.

    Attributes:
        ok: True when the value was stored.
        value: the value now stored (the old one when refused).
        reason: empty when ok, else why it was refused.
    """

    ok: bool
    value: float
    reason: str = ""


def _in_range(p: Param, v: float) -> bool:
    """``min <= v <= max`` in the parameter's own precision.

    A REAL32 value is float32, so its documented limits are too: 0.1 as float32
    (0.10000000149...) must pass ``max = 0.1``, as PARAM_SET of 0.1 carries it.
    """
    if p.type == ParamType.REAL32:
        return bool(np.float32(p.min) <= np.float32(v) <= np.float32(p.max))
    return p.min <= v <= p.max


def _canonical(p: Param, value: float) -> float | int | None:
    """The value as stored for the parameter's type, or None if it cannot be."""
    v = float(value)
    if not math.isfinite(v):
        return None
    if p.type == ParamType.INT32:
        if v != round(v):
            return None
        return int(round(v))
    return float(np.float32(v))


class ParamStore:
    """The live parameter values, range-checked.

    Args:
        overrides: name -> value applied on top of the defaults (each checked).

    Raises:
        ValueError: an override names an unknown parameter or is out of range.
    """

    def __init__(self, overrides: Mapping[str, float] | None = None) -> None:
        self._values: dict[str, float | int] = {
            p.name: _canonical(p, p.default) for p in PARAMS  # type: ignore[misc]
        }
        self.version = 0
        for name, value in (overrides or {}).items():
            result = self.set(name, value)
            if not result.ok:
                raise ValueError(result.reason)

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    @staticmethod
    def spec(name: str) -> Param:
        """The table row of `name` (KeyError when unknown)."""
        return _BY_NAME[name]

    @staticmethod
    def index(name: str) -> int:
        """The stable PARAM_VALUE index of `name` (KeyError when unknown)."""
        return _INDEX[name]

    def set(self, name: str, value: float) -> SetResult:
        """Store a value after checking name, type and range.

        Args:
            name: parameter id.
            value: new value (REAL32 is rounded to float32; INT32 must be integral).

        Returns:
            The outcome; on refusal the old value stays and `reason` says why.
        """
        p = _BY_NAME.get(name)
        if p is None:
            return SetResult(False, math.nan, f"unknown parameter {name!r}")
        old = self._values[name]
        v = _canonical(p, value)
        if v is None:
            return SetResult(False, old, f"{name}: {value!r} is not a valid {p.type.name}")
        if not _in_range(p, v):
            shown = f"{np.float32(v)}" if p.type == ParamType.REAL32 else f"{v}"
            return SetResult(False, old, f"{name}: {shown} outside [{p.min}, {p.max}] {p.unit}")
        if v != old:
            self._values[name] = v
            self.version += 1
        return SetResult(True, v)

    def as_dict(self) -> dict[str, float | int]:
        """A copy of all values, in table order."""
        return dict(self._values)

    def load_text(self, text: str) -> list[str]:
        """Apply a parameter file's contents (see `parse_param_text`).

        Returns:
            One reason per line that was not applied (empty when all were).
        """
        problems: list[str] = []
        for name, value in parse_param_text(text).items():
            result = self.set(name, value)
            if not result.ok:
                problems.append(result.reason)
        return problems

    def load_file(self, path: str | Path) -> list[str]:
        """Apply a parameter file from disk; returns the reasons of refused lines.

        Raises:
            ValueError: not a regular file, larger than 1 MiB, not UTF-8, a number of
                more than 100 digits, or a line that is neither form (`parse_param_text`).
            OSError: the file cannot be read.
        """
        text = read_text(path, MAX_SETTINGS_BYTES)
        check_structure(text, str(path), "text")
        return self.load_text(text)


def parse_param_text(text: str) -> dict[str, float]:
    """Parse a parameter file: QGC's tab-separated export or plain ``NAME VALUE`` lines.

    QGC rows are ``sysid compid NAME VALUE TYPE``; MAVProxy/ArduPilot ``.parm``
    rows are ``NAME VALUE`` or ``NAME,VALUE``. ``#`` starts a comment.

    Raises:
        ValueError: a line that is neither form, naming its line number.
    """
    out: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        try:
            if len(fields) == 2:
                out[fields[0]] = float(fields[1])
            elif len(fields) == 5:
                out[fields[2]] = float(fields[3])
            else:
                raise ValueError
        except ValueError:
            raise ValueError(f"parameter file line {lineno}: cannot read {raw!r}") from None
    return out
