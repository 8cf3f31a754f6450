"""Health grading on crafted ESTIMATOR_STATUS, NAMED_VALUE_FLOAT, SYS_STATUS and VIBRATION."""

from types import MappingProxyType

import pytest

from groundnav.config import HealthConfig
from groundnav.model import health as h
from groundnav.model.telemetry import EstimatorState, SensorStatus, VibrationState

CFG = HealthConfig()
GOOD_FLAGS = 831  # attitude, velocities, positions, predicted positions


def est(flags=GOOD_FLAGS, t_s=0.0, **ratios):
    base = {"vel_ratio": 0.1, "pos_horiz_ratio": 0.1, "pos_vert_ratio": 0.1, "mag_ratio": 0.1}
    base.update(ratios)
    return EstimatorState(t_s, flags, MappingProxyType(base), 0.5, 0.8)


def grade(estimator, named=None, now_s=0.0, fix=3, config=CFG):
    return h.grade_estimator(estimator, named or {}, now_s, fix, config)


def test_healthy_gps_solution_is_green_without_findings():
    report = grade(est(), {"gps_p_tr": 0.2, "gps_v_tr": 0.3})
    assert report.grade is h.Grade.GREEN
    assert report.findings == ()
    assert report.ratios["gps_p_tr"] == 0.2 and report.ratios["vel_ratio"] == 0.1


@pytest.mark.parametrize(("ratio", "expected"), [
    (0.49, h.Grade.GREEN), (0.5, h.Grade.AMBER), (0.99, h.Grade.AMBER), (1.0, h.Grade.RED), (1.8, h.Grade.RED),
])
def test_worst_ratio_sets_the_grade_at_the_documented_thresholds(ratio, expected):
    assert grade(est(mag_ratio=ratio)).grade is expected


def test_rejected_named_source_gets_plain_language_finding():
    report = grade(est(), {"gps_p_tr": 1.8, "gps_p_inn": 4.0})
    assert report.grade is h.Grade.RED
    assert report.findings[0].text == "GPS position rejected: test ratio 1.8"
    assert "gps_p_inn" not in report.ratios  # innovations are not test ratios


def test_amber_ratio_finding_names_the_source():
    report = grade(est(pos_vert_ratio=0.7))
    assert report.grade is h.Grade.AMBER
    assert report.findings[0].text == "Vertical position innovation high: test ratio 0.70"


def test_a_source_reported_twice_gives_one_finding_from_the_worse_ratio():
    report = grade(est(hagl_ratio=0.6), {"hagl_tr": 0.8, "mag_tr": 0.55})
    texts = [f.text for f in report.findings]
    assert texts.count("Height above ground innovation high: test ratio 0.80") == 1
    assert not any("test ratio 0.60" in t for t in texts)
    assert "Magnetometer innovation high: test ratio 0.55" in texts  # mag_ratio 0.1 is the better one


@pytest.mark.parametrize(("flags", "text"), [
    (GOOD_FLAGS & ~h.ATTITUDE, "Attitude estimate not valid"),
    (GOOD_FLAGS & ~h.VELOCITY_HORIZ, "Horizontal velocity estimate not valid"),
    (GOOD_FLAGS & ~h.POS_HORIZ_ABS, "Absolute horizontal position not valid although GPS has a 3D fix"),
    (GOOD_FLAGS | h.GPS_GLITCH, "GPS glitch: GPS measurements are being rejected"),
    (GOOD_FLAGS | h.ACCEL_ERROR, "Accelerometer error detected by the estimator"),
])
def test_missing_required_flags_and_error_flags_are_red(flags, text):
    report = grade(est(flags=flags))
    assert report.grade is h.Grade.RED
    assert text in [f.text for f in report.findings]


def test_absolute_position_not_required_without_gps_fix():
    assert grade(est(flags=GOOD_FLAGS & ~h.POS_HORIZ_ABS), fix=1).grade is h.Grade.GREEN


def test_constant_position_mode_is_amber():
    report = grade(est(flags=GOOD_FLAGS | h.CONST_POS_MODE))
    assert report.grade is h.Grade.AMBER
    assert "constant-position mode" in report.findings[0].text


def test_missing_or_stale_estimator_status_is_amber():
    assert grade(None).grade is h.Grade.AMBER
    stale = grade(est(t_s=0.0), now_s=CFG.estimator_stale_s + 1.0)
    assert stale.grade is h.Grade.AMBER and "stale" in stale.findings[0].text


def test_stricter_red_threshold_option():
    strict = HealthConfig(ratio_red=0.8)
    assert grade(est(mag_ratio=0.85), config=strict).grade is h.Grade.RED


def test_red_findings_come_first_and_to_dict_shape():
    report = grade(est(mag_ratio=0.7), {"flow_tr": 2.0})
    assert [f.grade for f in report.findings] == [h.Grade.RED, h.Grade.AMBER]
    d = report.to_dict()
    assert d["grade"] == "red" and d["findings"][0] == "Optical flow rejected: test ratio 2.0"
    assert set(d) == {"grade", "ratios", "findings"}


def test_nan_named_ratio_is_ignored():
    assert "baro_tr" not in grade(est(), {"baro_tr": float("nan")}).ratios


def test_unhealthy_present_enabled_sensor_is_a_finding():
    ok = 0x1220FC2F
    report = h.grade_sensors(SensorStatus(0.0, ok, ok, ok & ~0x20, 25.0, 0.0))
    assert report.grade is h.Grade.RED and report.findings[0].text == "GPS unhealthy"
    prearm = h.grade_sensors(SensorStatus(0.0, ok, ok, ok & ~0x10000000, 25.0, 0.0))
    assert prearm.grade is h.Grade.AMBER and prearm.findings[0].text == "Pre-arm checks failing"
    assert h.grade_sensors(SensorStatus(0.0, ok, ok, ok, 25.0, 0.0)).grade is h.Grade.GREEN


def test_not_enabled_sensor_is_not_graded():
    report = h.grade_sensors(SensorStatus(0.0, 0x20, 0x0, 0x0, 0.0, 0.0))
    assert report.grade is h.Grade.GREEN


@pytest.mark.parametrize(("level", "expected"), [(10.0, h.Grade.GREEN), (30.0, h.Grade.AMBER), (60.0, h.Grade.RED)])
def test_vibration_levels(level, expected):
    assert h.grade_vibration(VibrationState(0.0, (1.0, 1.0, level), (0, 0, 0)), CFG).grade is expected


def test_accelerometer_clipping_is_amber():
    report = h.grade_vibration(VibrationState(0.0, (1.0, 1.0, 1.0), (0, 12, 0)), CFG)
    assert report.grade is h.Grade.AMBER and report.findings[0].text == "Accelerometer 1 clipped 12 times"


def test_describe_flags_lists_set_bits_in_the_dialects_words():
    assert h.describe_flags(h.ATTITUDE | h.GPS_GLITCH) == ["attitude estimate is good", "EKF has detected a GPS glitch"]
    assert len(h.ESTIMATOR_FLAG_NAMES) == 12  # every ESTIMATOR_STATUS_FLAGS bit, none typed here


def test_one_rule_grades_ratios_and_vibration_with_the_configs_thresholds():
    strict = HealthConfig(ratio_amber=0.3, ratio_red=0.8, vibration_amber_mps2=5.0, vibration_red_mps2=10.0)
    assert [h.ratio_grade(r, strict) for r in (0.29, 0.3, 0.8)] == [h.Grade.GREEN, h.Grade.AMBER, h.Grade.RED]
    assert h.ratio_grade(0.9, CFG) is h.Grade.AMBER and h.ratio_grade(0.9, strict) is h.Grade.RED
    assert [h.vibration_grade(v, strict) for v in (4.0, 5.0, 10.0)] == [h.Grade.GREEN, h.Grade.AMBER, h.Grade.RED]
    assert h.vibration_grade(12.0, CFG) is h.Grade.GREEN
    assert h.ratio_grade(float("nan"), CFG) is h.Grade.RED


def test_source_ratios_give_one_row_per_source_with_the_raw_names_behind_it():
    rows = h.source_ratios({"gps_p_tr": 0.2, "mag_ratio": 0.1, "mag_tr": 0.4, "vel_ratio": 0.3, "tas_ratio": 0.0}, airspeed_sensor=False)
    assert [(r.label, r.value) for r in rows] == [("Velocity", 0.3), ("Magnetometer", 0.4), ("GPS position", 0.2)]
    assert rows[1].raw == (("mag_tr", 0.4), ("mag_ratio", 0.1))
    assert "Airspeed" in [r.label for r in h.source_ratios({"tas_ratio": 0.3})]
