"""Every estimator of a vehicle on its own: the autopilot's (component 1) and a companion's (191)."""

import math

import pytest

from groundnav.config import HealthConfig
from groundnav.link import messages as mav
from groundnav.model.health import grade_vehicle
from groundnav.model.telemetry import NAMED_VALUES_MAX, TelemetryStore

AUTOPILOT, COMPANION = 1, 191


def feed(store: TelemetryStore, component: int, now_s: float, *msgs) -> None:
    """Send `msgs` from (system 1, `component`) through the wire into the store."""
    enc, dec = mav.Encoder(1, component), mav.Parser()
    for msg in msgs:
        for got in dec.feed(enc.encode(msg)):
            store.ingest(got, now_s)


def heartbeat():
    return mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=4, mavlink_version=3)


def status(flags=831, vel=0.1):
    return mav.make("ESTIMATOR_STATUS", time_usec=1, flags=flags, vel_ratio=vel, pos_horiz_ratio=0.1, pos_vert_ratio=0.1,
                    mag_ratio=0.1, hagl_ratio=0.0, tas_ratio=0.0, pos_horiz_accuracy=0.4, pos_vert_accuracy=0.6)


def local(x, y, z):
    return mav.make("LOCAL_POSITION_NED", time_boot_ms=1, x=x, y=y, z=z, vx=0.0, vy=0.0, vz=0.0)


def attitude(roll=0.0, pitch=0.0, yaw=0.0):
    return mav.make("ATTITUDE", time_boot_ms=1, roll=roll, pitch=pitch, yaw=yaw, rollspeed=0.0, pitchspeed=0.0,
                    yawspeed=0.0)


def odometry(x, y, z, yaw_rad=0.0, frame=1):
    q = [math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)]
    return mav.make("ODOMETRY", time_usec=1, frame_id=frame, child_frame_id=12, x=x, y=y, z=z, q=q, vx=0.0, vy=0.0,
                    vz=0.0, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0, pose_covariance=[0.0] * 21,
                    velocity_covariance=[0.0] * 21)


def named(name, value):
    return mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name=name, value=value)


def two_estimators(companion_pos=(3.0, 4.0, -10.5), companion_yaw=0.05, now_s=1.0) -> TelemetryStore:
    store = TelemetryStore()
    feed(store, AUTOPILOT, now_s, heartbeat(), status(), local(0.0, 0.0, -10.0), attitude(yaw=0.0), named("gps_p_tr", 0.2))
    feed(store, COMPANION, now_s, status(flags=831, vel=0.7), odometry(*companion_pos, yaw_rad=companion_yaw),
         named("gps_p_tr", 0.9))
    return store


def test_a_companions_estimate_is_kept_apart_from_the_autopilots():
    snap = two_estimators().snapshot(1, 1.0)
    # the vehicle's own fields stay the autopilot's
    assert snap.estimator.ratios["vel_ratio"] == pytest.approx(0.1)
    assert snap.named_values["gps_p_tr"] == pytest.approx(0.2)
    assert snap.pos_ned_m == (0.0, 0.0, -10.0)
    assert [(e.component, e.name) for e in snap.estimates] == [(1, "autopilot"), (191, "companion")]
    comp = snap.estimate(COMPANION)
    assert comp.status.ratios["vel_ratio"] == pytest.approx(0.7)
    assert comp.named_values["gps_p_tr"] == pytest.approx(0.9)
    assert comp.pos_ned_m == pytest.approx((3.0, 4.0, -10.5))
    assert comp.yaw_rad == pytest.approx(0.05) and comp.roll_rad == pytest.approx(0.0, abs=1e-9)


def test_differences_and_a_disagreement_finding_beyond_the_thresholds():
    snap = two_estimators().snapshot(1, 1.0)
    health = grade_vehicle(snap, HealthConfig())
    (d,) = health.differences
    assert (d.component, d.reference) == (COMPANION, AUTOPILOT)
    assert d.horizontal_m == pytest.approx(5.0) and d.vertical_m == pytest.approx(0.5)
    assert d.attitude_deg == pytest.approx(math.degrees(0.05), rel=1e-3)
    texts = [f.text for f in health.agreement.findings]
    assert texts == ["The companion and autopilot estimates disagree horizontally: 5.0 m (> 2 m)"]
    assert health.grade.value == "amber"
    # within the thresholds: no finding
    close = two_estimators(companion_pos=(1.0, 1.0, -10.5), companion_yaw=math.radians(2.0)).snapshot(1, 1.0)
    assert grade_vehicle(close, HealthConfig()).agreement.findings == ()
    # an attitude 4 degrees off is one, at the config's threshold
    tilted = two_estimators(companion_pos=(0.0, 0.0, -10.0), companion_yaw=math.radians(4.0)).snapshot(1, 1.0)
    texts = [f.text for f in grade_vehicle(tilted, HealthConfig()).agreement.findings]
    assert texts == ["The companion and autopilot estimates disagree in attitude: 4.0 ° (> 3 °)"]
    assert grade_vehicle(tilted, HealthConfig(estimator_disagree_deg=5.0)).agreement.findings == ()


def test_status_json_lists_the_estimators_and_their_difference():
    from groundnav.commands.status import json_safe, status_dict

    snap = two_estimators().snapshot(1, 1.0)
    out = json_safe(status_dict(snap, grade_vehicle(snap, HealthConfig()), None))["estimators"]
    assert [c["name"] for c in out["components"]] == ["autopilot", "companion"]
    assert out["differences"][0]["horizontal_m"] == pytest.approx(5.0) and out["grade"] == "amber"
    assert out["findings"] == ["The companion and autopilot estimates disagree horizontally: 5.0 m (> 2 m)"]


def test_the_followed_estimator_is_the_one_graded():
    snap = two_estimators(companion_pos=(0.0, 0.0, -10.0), companion_yaw=0.0).snapshot(1, 1.0)
    assert grade_vehicle(snap, HealthConfig()).estimator.grade.value == "green"
    mine = grade_vehicle(snap, HealthConfig(), COMPANION).estimator
    assert mine.grade.value == "amber" and mine.ratios["gps_p_tr"] == pytest.approx(0.9)


def test_a_stale_estimate_is_not_compared_and_a_followed_one_says_so():
    store = two_estimators()
    feed(store, AUTOPILOT, 20.0, local(0.0, 0.0, -10.0), attitude())  # the companion went quiet at 1 s
    snap = store.snapshot(1, 20.0)
    health = grade_vehicle(snap, HealthConfig(), COMPANION)
    (d,) = health.differences
    assert math.isnan(d.horizontal_m) and math.isnan(d.attitude_deg)
    assert [f.text for f in health.agreement.findings] == ["The companion estimate is stale: last received 19 s ago"]


def test_odometry_in_a_frame_other_than_local_ned_gives_no_position():
    store = TelemetryStore()
    feed(store, COMPANION, 1.0, odometry(1.0, 2.0, 3.0, frame=20))  # MAV_FRAME_LOCAL_FRD: not the autopilot's NED
    e = store.snapshot(1, 1.0).estimate(COMPANION)
    assert e.pos_ned_m is None and e.q_wxyz is not None


def test_per_source_values_alone_make_no_estimator_and_hostile_names_are_bounded():
    store = TelemetryStore()
    for i in range(NAMED_VALUES_MAX + 50):
        feed(store, 42, 1.0, named(f"v{i}", 1.0))
    assert store.snapshot(1, 1.0).estimates == ()
    feed(store, 42, 1.0, attitude())
    (e,) = store.snapshot(1, 1.0).estimates
    assert e.name == "component 42" and len(e.named_values) == NAMED_VALUES_MAX
