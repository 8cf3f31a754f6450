from collections import Counter
from dataclasses import replace

import pytest

from tests.mavlink.harness import API, GCS, Harness, command_long, of_type
from vehicle_sim.mavlink.telemetry import sys_status
from vehicle_sim.mavlink.wire import mav


def _counts(h: Harness, link: int, seconds: float = 4.0) -> Counter:
    return Counter(m.get_type() for m in h.advance(seconds, step_s=0.005, link=link))


@pytest.fixture(scope="module")
def counts():
    """Message counts per link over 4 s of wall clock, nothing requested."""
    h = Harness()
    msgs = h.advance(4.0, step_s=0.005, link=None)
    per_link = {API: Counter(), GCS: Counter()}
    from vehicle_sim.mavlink.wire import Decoder

    for link, data in h.raw:
        per_link[link].update(m.get_type() for m in Decoder().decode_datagram(data))
    assert msgs
    return per_link


@pytest.mark.parametrize(
    "kind, api_hz, gcs_hz",
    [
        ("ATTITUDE", 50, 15),
        ("GLOBAL_POSITION_INT", 50, 5),
        ("SYS_STATUS", 5, 1),
        ("EXTENDED_SYS_STATE", 5, 1),
        ("ESTIMATOR_STATUS", 5, 5),
        ("GPS_RAW_INT", 5, 1),
        ("HIGHRES_IMU", 50, 0),
        ("MISSION_CURRENT", 1, 1),
    ],
)
def test_streams_run_at_px4_like_default_rates_without_any_request(counts, kind, api_hz, gcs_hz):
    assert abs(counts[API][kind] - 4 * api_hz) <= max(1, 0.05 * 4 * api_hz)
    assert abs(counts[GCS][kind] - 4 * gcs_hz) <= max(1, 0.05 * 4 * gcs_hz)


def test_named_value_float_carries_ratio_innovation_and_variance_per_source():
    msgs = of_type(Harness().advance(0.3, link=GCS), "NAMED_VALUE_FLOAT")
    assert {m.name for m in msgs} == {"gps_p_tr", "gps_p_inn", "gps_p_ivar"}
    values = {m.name: m.value for m in msgs}
    assert values["gps_p_tr"] == pytest.approx(0.2)


def test_set_message_interval_changes_one_link_only_and_minus_one_stops():
    h = Harness()
    (ack,) = h.send(command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32.0, 100_000.0), GCS)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert 19 <= _counts(h, GCS, 2.0)["LOCAL_POSITION_NED"] <= 21
    h.send(command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32.0, -1.0), GCS)
    assert _counts(h, GCS, 2.0)["LOCAL_POSITION_NED"] == 0
    assert _counts(h, API, 1.0)["LOCAL_POSITION_NED"] >= 28
    h.send(command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 32.0, 0.0), GCS)
    assert 1 <= _counts(h, GCS, 2.0)["LOCAL_POSITION_NED"] <= 3


def test_set_message_interval_for_a_message_we_cannot_stream_fails():
    (ack,) = Harness().send(command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 148.0, 1e6))
    assert ack.result == mav.MAV_RESULT_FAILED


def test_get_message_interval_reports_the_period():
    out = Harness().send(command_long(mav.MAV_CMD_GET_MESSAGE_INTERVAL, 30.0), GCS)
    (reply,) = of_type(out, "MESSAGE_INTERVAL")
    assert reply.message_id == 30 and reply.interval_us == 66667


def test_request_message_sends_a_stream_message_once_and_denies_unknown_ids():
    h = Harness()
    out = h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 242.0))
    assert of_type(out, "COMMAND_ACK")[0].result == mav.MAV_RESULT_ACCEPTED
    (home,) = of_type(out, "HOME_POSITION")
    assert home.latitude == 320600000 and home.altitude == 20000
    (ack,) = h.send(command_long(mav.MAV_CMD_REQUEST_MESSAGE, 395.0))  # COMPONENT_INFORMATION: not served
    assert ack.result == mav.MAV_RESULT_DENIED


def test_get_home_position_command_is_answered_like_px4():
    out = Harness().send(command_long(mav.MAV_CMD_GET_HOME_POSITION, target=(1, 0)))
    assert [m.get_type() for m in out] == ["COMMAND_ACK", "HOME_POSITION"]


def test_sys_status_clears_gps_health_when_gps_unhealthy_and_prearm_when_checks_fail():
    h = Harness()
    snap = h.vehicle.snapshot()
    healthy = sys_status(snap)
    assert healthy.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_GPS
    assert healthy.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK
    assert healthy.onboard_control_sensors_health & mav.MAV_SYS_STATUS_GEOFENCE
    sick = sys_status(replace(snap, health=replace(snap.health, gps_ok=False, prearm_ok=False)))
    assert not sick.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_GPS
    assert not sick.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK
    assert sick.onboard_control_sensors_present & mav.MAV_SYS_STATUS_SENSOR_GPS


def test_builders_survive_nan_and_out_of_range_values():
    from vehicle_sim.mavlink.telemetry import BUILDERS
    from vehicle_sim.mavlink.wire import Encoder

    snap = Harness().vehicle.snapshot()
    nan = float("nan")
    bad = replace(
        snap, lat_deg=nan, alt_amsl_m=1e12, yaw_rad=nan, vel_ned_mps=(nan, 1e9, -1e9),
        gps=replace(snap.gps, eph_m=nan, speed_mps=1e9, course_deg=-5.0),
        battery=replace(snap.battery, voltage_v=nan, current_a=1e9, remaining_pct=500),
        origin_lla=(nan, 500.0, 1e12),
    )  # fmt: skip
    enc = Encoder(1, 1)
    for builder in BUILDERS.values():
        built = builder(bad)
        for msg in built if isinstance(built, list) else [built] if built else []:
            assert enc.pack(msg)


def test_before_the_estimate_has_an_origin_no_float_field_is_nan():
    """MAVLink floats here have no "unknown" value: a NaN VFR_HUD altitude stopped MAVProxy's
    main loop ("GPS lock at %u meters") when it connected during the first seconds after boot."""
    import math

    from vehicle_sim.mavlink.telemetry import BUILDERS

    snap = Harness().vehicle.snapshot()
    nan = float("nan")
    booting = replace(
        snap, lat_deg=nan, lon_deg=nan, alt_amsl_m=nan, position_valid=False, home=None,
        estimator=replace(snap.estimator, pos_horiz_accuracy_m=nan, pos_vert_accuracy_m=nan),
    )  # fmt: skip
    sent = []
    for builder in BUILDERS.values():
        built = builder(booting)
        sent += built if isinstance(built, list) else [built] if built else []
    for msg in sent:
        for name in msg.get_fieldnames():
            value = getattr(msg, name)
            assert all(math.isfinite(v) for v in (value if isinstance(value, list) else [value])
                       if isinstance(v, float)), (msg.get_type(), name)  # fmt: skip
    (hud,) = [m for m in sent if m.get_type() == "VFR_HUD"]
    assert hud.alt == pytest.approx(booting.sensors.pressure_alt_m)  # the barometer's, as PX4
    assert "ESTIMATOR_STATUS" not in {m.get_type() for m in sent}
