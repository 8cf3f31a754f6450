"""Health grading: estimator, sensors and vibration turned into green/amber/red plus findings.

Estimator (docs/estimator.md section 4.7): the worst test ratio over ESTIMATOR_STATUS
and the vehicle's per-source NAMED_VALUE_FLOAT ``<source>_tr`` values sets the
grade (green < 0.5, amber 0.5 to < 1, red >= 1, thresholds in `HealthConfig`);
red also when a required solution flag is missing or GPS_GLITCH / ACCEL_ERROR is
set. Each problem becomes a plain-language `Finding` ("GPS position rejected:
test ratio 1.8"). SYS_STATUS and VIBRATION are graded the same way. When a vehicle
carries several estimators (autopilot and companion, ``model/estimates.py``), the one
the user follows is graded and each other is compared with the autopilot's: a
difference beyond `HealthConfig`'s ``estimator_disagree_*`` is a finding.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType

from pymavlink.dialects.v20 import common as _dialect

from groundnav.config import HealthConfig
from groundnav.model.estimates import MAV_COMP_ID_AUTOPILOT1, EstimateDifference, EstimateState, difference
from groundnav.model.telemetry import EstimatorState, SensorStatus, VehicleSnapshot, VibrationState


class Grade(Enum):
    """Traffic-light grade; compare with `worst`."""

    GREEN = "green"
    AMBER = "amber"
    RED = "red"


_RANK = {Grade.GREEN: 0, Grade.AMBER: 1, Grade.RED: 2}


def worst(*grades: Grade) -> Grade:
    """The most severe of `grades` (green if none)."""
    return max(grades, key=_RANK.__getitem__, default=Grade.GREEN)


@dataclass(frozen=True)
class Finding:
    """One problem worth telling the user.

    Attributes:
        grade: amber or red.
        source: what it is about (``"gps_p_tr"``, ``"flags"``, ``"SYS_STATUS"``, ``"VIBRATION"``).
        text: plain-language sentence.
    """

    grade: Grade
    source: str
    text: str


@dataclass(frozen=True)
class HealthReport:
    """A grade with the figures and findings behind it.

    Attributes:
        grade: the worst of the ratios and findings.
        ratios: every test ratio considered, by name.
        findings: amber/red findings, red first.
    """

    grade: Grade
    ratios: MappingProxyType
    findings: tuple[Finding, ...]

    def to_dict(self) -> dict:
        """``{"grade", "ratios", "findings": [text, ...]}`` for JSON output."""
        return {
            "grade": self.grade.value,
            "ratios": dict(self.ratios),
            "findings": [f.text for f in self.findings],
        }


_NO_FINDINGS = HealthReport(Grade.GREEN, MappingProxyType({}), ())


@dataclass(frozen=True)
class VehicleHealth:
    """All gradings of one vehicle and their worst.

    Attributes:
        estimator: the followed estimator's. sensors, vibration: the vehicle's.
        agreement: the estimators' agreement (findings when two disagree or one goes stale).
        differences: each estimator other than the autopilot's against it.
    """

    estimator: HealthReport
    sensors: HealthReport
    vibration: HealthReport
    agreement: HealthReport = _NO_FINDINGS
    differences: tuple[EstimateDifference, ...] = ()

    @property
    def grade(self) -> Grade:
        """The worst of them."""
        return worst(self.estimator.grade, self.sensors.grade, self.vibration.grade, self.agreement.grade)


# ESTIMATOR_STATUS_FLAGS bits the grading tests, from the dialect.
ATTITUDE = _dialect.ESTIMATOR_ATTITUDE
VELOCITY_HORIZ = _dialect.ESTIMATOR_VELOCITY_HORIZ
VELOCITY_VERT = _dialect.ESTIMATOR_VELOCITY_VERT
POS_HORIZ_ABS = _dialect.ESTIMATOR_POS_HORIZ_ABS
POS_VERT_ABS = _dialect.ESTIMATOR_POS_VERT_ABS
CONST_POS_MODE = _dialect.ESTIMATOR_CONST_POS_MODE
GPS_GLITCH = _dialect.ESTIMATOR_GPS_GLITCH
ACCEL_ERROR = _dialect.ESTIMATOR_ACCEL_ERROR


def _flag_meaning(description: str) -> str:
    """The dialect's "True if the attitude estimate is good" as "attitude estimate is good"."""
    text = " ".join(description.split()).removeprefix("True if ").removeprefix("the ")
    return text.rstrip(".")


#: (bit, plain-language meaning when set), in bit order, generated from the dialect's enum.
ESTIMATOR_FLAG_NAMES: tuple[tuple[int, str], ...] = tuple(
    (bit, _flag_meaning(entry.description))
    for bit, entry in sorted(_dialect.enums["ESTIMATOR_STATUS_FLAGS"].items())
    if not entry.name.endswith("_ENUM_END")
)

_GPS_FIX_3D = 3
NAMED_RATIO_SUFFIX = "_tr"

#: ESTIMATOR_STATUS ratios in the order of QGC's estimator panel, with their plain labels.
_RATIO_LABELS = {
    "vel_ratio": "Velocity",
    "pos_horiz_ratio": "Horizontal position",
    "pos_vert_ratio": "Vertical position",
    "mag_ratio": "Magnetometer",
    "hagl_ratio": "Height above ground",
    "tas_ratio": "Airspeed",
}
#: The per-source NAMED_VALUE_FLOATs are ``<source><suffix>``: test ratio, innovation, innovation variance.
NAMED_SUFFIXES = (NAMED_RATIO_SUFFIX, "_inn", "_ivar")
#: The sources vehicle-sim sends (its ``nav/health.py`` SOURCES: the wire contract, held by a test) and
#: their plain labels; then names other vehicles use for the same sources, and ``acc``, what
#: vehicle-sim called the accelerometer before it had one vocabulary.
SOURCE_LABELS = {
    "gps_p": "GPS position",
    "gps_v": "GPS velocity",
    "mag": "Magnetometer",
    "baro": "Baro height",
    "flow": "Optical flow",
    "accel": "Accelerometer tilt",
    "hagl": "Height above ground",
    "acc": "Accelerometer tilt",
    "gps": "GPS",
    "gps_pos": "GPS position",
    "gps_vel": "GPS velocity",
    "baro_h": "Baro height",
    "rng": "Range finder",
}

#: MAV_SYS_STATUS_SENSOR bits: (bit, label, grade when unhealthy).
SENSOR_BITS: tuple[tuple[int, str, Grade], ...] = (
    (0x1, "Gyro", Grade.RED),
    (0x2, "Accelerometer", Grade.RED),
    (0x4, "Magnetometer", Grade.RED),
    (0x8, "Barometer", Grade.RED),
    (0x10, "Airspeed sensor", Grade.RED),
    (0x20, "GPS", Grade.RED),
    (0x40, "Optical flow", Grade.RED),
    (0x80, "Vision position", Grade.RED),
    (0x100, "Laser position", Grade.RED),
    (0x200, "External ground truth", Grade.AMBER),
    (0x400, "Angular rate control", Grade.RED),
    (0x800, "Attitude stabilization", Grade.RED),
    (0x1000, "Yaw position control", Grade.RED),
    (0x2000, "Altitude control", Grade.RED),
    (0x4000, "Position control", Grade.RED),
    (0x8000, "Motor outputs", Grade.RED),
    (0x10000, "RC receiver", Grade.AMBER),
    (0x20000, "Gyro 2", Grade.AMBER),
    (0x40000, "Accelerometer 2", Grade.AMBER),
    (0x80000, "Magnetometer 2", Grade.AMBER),
    (0x100000, "Geofence (breached)", Grade.AMBER),
    (0x200000, "AHRS", Grade.RED),
    (0x400000, "Terrain", Grade.AMBER),
    (0x800000, "Reverse motor", Grade.AMBER),
    (0x1000000, "Logging", Grade.AMBER),
    (0x2000000, "Battery", Grade.RED),
    (0x4000000, "Proximity sensor", Grade.AMBER),
    (0x8000000, "Satellite communication", Grade.AMBER),
    (0x10000000, "Pre-arm checks", Grade.AMBER),
    (0x20000000, "Obstacle avoidance", Grade.AMBER),
    (0x40000000, "Propulsion", Grade.RED),
)


def describe_flags(flags: int) -> list[str]:
    """The meanings of the ESTIMATOR_STATUS flag bits that are set."""
    return [text for bit, text in ESTIMATOR_FLAG_NAMES if flags & bit]


def threshold_grade(value: float, amber: float, red: float) -> Grade:
    """The one grading rule: green below `amber`, amber below `red`, red at or above it (NaN is red)."""
    if value >= red or value != value:
        return Grade.RED
    if value >= amber:
        return Grade.AMBER
    return Grade.GREEN


def ratio_grade(ratio: float, config: HealthConfig) -> Grade:
    """Grade one test ratio against ``HealthConfig.ratio_amber`` / ``ratio_red``."""
    return threshold_grade(ratio, config.ratio_amber, config.ratio_red)


def vibration_grade(level_mps2: float, config: HealthConfig) -> Grade:
    """Grade one axis's vibration level against ``HealthConfig.vibration_amber_mps2`` / ``vibration_red_mps2``."""
    return threshold_grade(level_mps2, config.vibration_amber_mps2, config.vibration_red_mps2)


@dataclass(frozen=True)
class SourceRatio:
    """One aiding source's test ratio as QGC's estimator panel shows it: a plain label and the worst
    of the raw values behind it (ESTIMATOR_STATUS and a NAMED_VALUE_FLOAT can both report one source).

    Attributes:
        label: plain name (``"Magnetometer"``).
        value: the worst (largest) of the raw ratios (NaN only when all are).
        raw: (raw name, value) pairs behind it, worst first (``(("mag_tr", 0.4), ("mag_ratio", 0.1))``).
    """

    label: str
    value: float
    raw: tuple[tuple[str, float], ...]


#: Airspeed: what a vehicle without an airspeed sensor (a quadrotor) still sends as 0.
AIRSPEED_RATIO = "tas_ratio"
#: MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE: the vehicle has an airspeed sensor.
AIRSPEED_SENSOR_BIT = 0x10


def source_ratios(ratios: Mapping[str, float], airspeed_sensor: bool = True) -> tuple[SourceRatio, ...]:
    """One row per source: ESTIMATOR_STATUS sources in QGC's order, then the named sources by label.

    Args:
        ratios: raw test ratios by name (``vel_ratio``, ``mag_tr``, ...).
        airspeed_sensor: False drops ``tas_ratio`` (a quadrotor has no airspeed to test).
    """
    by_label: dict[str, list[tuple[str, float]]] = {}
    for name, value in ratios.items():
        if name == AIRSPEED_RATIO and not airspeed_sensor:
            continue
        by_label.setdefault(ratio_label(name), []).append((name, value))
    panel = [label for label in _RATIO_LABELS.values() if label in by_label]
    order = panel + sorted(label for label in by_label if label not in panel)
    rows = []
    for label in order:
        raw = tuple(sorted(by_label[label], key=lambda nv: -nv[1] if math.isfinite(nv[1]) else math.inf))  # NaN last
        rows.append(SourceRatio(label, raw[0][1], raw))
    return tuple(rows)


def ratio_label(name: str) -> str:
    """Plain-language name of a ratio: ``"gps_p_tr"`` -> ``"GPS position"``."""
    if name in _RATIO_LABELS:
        return _RATIO_LABELS[name]
    source = name.removesuffix(NAMED_RATIO_SUFFIX)
    return SOURCE_LABELS.get(source, source.replace("_", " ").upper())


def grade_estimator(
    estimator: EstimatorState | None,
    named_values: Mapping[str, float],
    now_s: float,
    gps_fix_type: int | None,
    config: HealthConfig,
) -> HealthReport:
    """Grade the navigation solution.

    Args:
        estimator: the latest ESTIMATOR_STATUS (None if never received).
        named_values: the latest NAMED_VALUE_FLOAT values; names ending ``_tr`` are test ratios.
        now_s: current time on the same clock as ``estimator.t_s``, s.
        gps_fix_type: GPS_RAW_INT fix type (absolute position is required from a 3D fix on).
        config: thresholds.
    """
    ratios: dict[str, float] = {}
    findings: list[Finding] = []
    if estimator is None:
        findings.append(Finding(Grade.AMBER, "ESTIMATOR_STATUS", "No ESTIMATOR_STATUS received yet"))
    else:
        ratios.update(estimator.ratios)
        age_s = now_s - estimator.t_s
        if age_s > config.estimator_stale_s:
            findings.append(
                Finding(Grade.AMBER, "ESTIMATOR_STATUS", f"Estimator status stale: last received {age_s:.0f} s ago")
            )
        findings.extend(_flag_findings(estimator.flags, gps_fix_type))
    for name, value in named_values.items():
        if name.endswith(NAMED_RATIO_SUFFIX) and math.isfinite(value):
            ratios[name] = value
    # One finding per source: ESTIMATOR_STATUS and NAMED_VALUE_FLOAT can both carry one
    # (hagl_ratio and hagl_tr, mag_ratio and mag_tr); the worse of the two speaks.
    for row in source_ratios(ratios):
        label, value, name = row.label, row.value, row.raw[0][0]
        grade = ratio_grade(value, config)
        if grade is Grade.RED:
            findings.append(Finding(grade, name, f"{label} rejected: test ratio {value:.1f}"))
        elif grade is Grade.AMBER:
            findings.append(Finding(grade, name, f"{label} innovation high: test ratio {value:.2f}"))
    return _report(ratios, findings)


def _flag_findings(flags: int, gps_fix_type: int | None) -> list[Finding]:
    out = []

    def add(grade: Grade, text: str) -> None:
        out.append(Finding(grade, "flags", text))

    if not flags & ATTITUDE:
        add(Grade.RED, "Attitude estimate not valid")
    if not flags & VELOCITY_HORIZ:
        add(Grade.RED, "Horizontal velocity estimate not valid")
    if gps_fix_type is not None and gps_fix_type >= _GPS_FIX_3D and not flags & POS_HORIZ_ABS:
        add(Grade.RED, "Absolute horizontal position not valid although GPS has a 3D fix")
    if not flags & VELOCITY_VERT:
        add(Grade.AMBER, "Vertical velocity estimate not valid")
    if not flags & POS_VERT_ABS:
        add(Grade.AMBER, "Absolute height estimate not valid")
    if flags & CONST_POS_MODE:
        add(Grade.AMBER, "No horizontal aiding: estimator in constant-position mode")
    if flags & GPS_GLITCH:
        add(Grade.RED, "GPS glitch: GPS measurements are being rejected")
    if flags & ACCEL_ERROR:
        add(Grade.RED, "Accelerometer error detected by the estimator")
    return out


def grade_sensors(sensors: SensorStatus | None) -> HealthReport:
    """Grade SYS_STATUS: every present and enabled sensor whose health bit is clear is a finding."""
    if sensors is None:
        return _report({}, [Finding(Grade.AMBER, "SYS_STATUS", "No SYS_STATUS received yet")])
    findings = []
    for bit, label, grade in SENSOR_BITS:
        if sensors.present & bit and sensors.enabled & bit and not sensors.health & bit:
            text = "Pre-arm checks failing" if bit == 0x10000000 else f"{label} unhealthy"
            findings.append(Finding(grade, "SYS_STATUS", text))
    return _report({}, findings)


def grade_vibration(vibration: VibrationState | None, config: HealthConfig) -> HealthReport:
    """Grade VIBRATION levels (amber/red thresholds in m/s^2) and accelerometer clipping."""
    if vibration is None:
        return _report({}, [])
    findings = []
    for axis, level in zip("xyz", vibration.vibration_mps2):
        grade = vibration_grade(level, config)
        if grade is Grade.RED:
            findings.append(Finding(Grade.RED, "VIBRATION", f"Vibration very high on {axis}: {level:.0f} m/s²"))
        elif grade is Grade.AMBER:
            findings.append(Finding(Grade.AMBER, "VIBRATION", f"Vibration high on {axis}: {level:.0f} m/s²"))
    for index, clips in enumerate(vibration.clipping):
        if clips > 0:
            findings.append(Finding(Grade.AMBER, "VIBRATION", f"Accelerometer {index} clipped {clips} times"))
    return _report({}, findings)


def grade_vehicle(snapshot: VehicleSnapshot, config: HealthConfig, component: int | None = None) -> VehicleHealth:
    """All gradings of a telemetry snapshot; the estimator graded is `component`'s (the autopilot's when None)."""
    fix = None if snapshot.gps is None else snapshot.gps.fix_type
    chosen = None if component is None else snapshot.estimate(component)
    status, named = (snapshot.estimator, snapshot.named_values) if chosen is None else (chosen.status, chosen.named_values)
    differences = estimate_differences(snapshot.estimates, snapshot.t_s, config)
    return VehicleHealth(
        estimator=grade_estimator(status, named, snapshot.t_s, fix, config),  # type: ignore[arg-type]
        sensors=grade_sensors(snapshot.sensors),
        vibration=grade_vibration(snapshot.vibration, config),
        agreement=grade_agreement(differences, chosen, snapshot.t_s, config),
        differences=differences,
    )


def estimate_differences(
    estimates: tuple[EstimateState, ...], now_s: float, config: HealthConfig
) -> tuple[EstimateDifference, ...]:
    """Each estimator against the autopilot's (the first heard when there is no autopilot estimate)."""
    if len(estimates) < 2:
        return ()
    ref = next((e for e in estimates if e.component == MAV_COMP_ID_AUTOPILOT1), estimates[0])
    return tuple(difference(e, ref, now_s, config.estimator_stale_s) for e in estimates if e is not ref)


def grade_agreement(
    differences: tuple[EstimateDifference, ...], chosen: EstimateState | None, now_s: float, config: HealthConfig
) -> HealthReport:
    """Findings for two estimators further apart than the thresholds, and for a followed estimate gone stale."""
    findings = []
    for d in differences:
        for value, limit, unit, how in (
            (d.horizontal_m, config.estimator_disagree_horiz_m, "m", "horizontally"),
            (d.vertical_m, config.estimator_disagree_vert_m, "m", "vertically"),
            (d.attitude_deg, config.estimator_disagree_deg, "°", "in attitude"),
        ):
            if math.isfinite(value) and value > limit:
                findings.append(Finding(Grade.AMBER, f"estimate:{d.component}",
                                        f"The {d.name} and autopilot estimates disagree {how}: {value:.1f} {unit} (> {limit:g} {unit})"))  # fmt: skip
    if chosen is not None:
        times = [t for t in (chosen.attitude_t_s, chosen.position_t_s) if t is not None]
        age_s = now_s - max(times) if times else math.inf
        if age_s > config.estimator_stale_s:
            when = f"last received {age_s:.0f} s ago" if times else "no attitude or position received"
            findings.append(Finding(Grade.AMBER, f"estimate:{chosen.component}", f"The {chosen.name} estimate is stale: {when}"))
    return _report({}, findings)


def _report(ratios: dict[str, float], findings: list[Finding]) -> HealthReport:
    findings.sort(key=lambda f: -_RANK[f.grade])
    return HealthReport(
        grade=worst(*(f.grade for f in findings)),
        ratios=MappingProxyType(ratios),
        findings=tuple(findings),
    )
