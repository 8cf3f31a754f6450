"""The telemetry store: decoding, histories, STATUSTEXT, speed."""

import math

import pytest

from groundnav.config import TelemetryConfig
from groundnav.link import messages as mav
from groundnav.model import modes
from groundnav.model.telemetry import TelemetryStore


class Feed:
    def __init__(self, store, sysid=1, compid=1):
        self.store, self.enc, self.parser = store, mav.Encoder(sysid, compid), mav.Parser()

    def __call__(self, name, now_s=0.0, /, **fields):
        msg = self.parser.feed(self.enc.encode(mav.make(name, **fields)))[0]
        self.store.ingest(msg, now_s)


def heartbeat(feed, custom_mode=modes.mode_from_name("MISSION").custom_mode, base_mode=1 | 128, mav_type=2,
              autopilot=12, now_s=0.0):
    feed("HEARTBEAT", now_s, type=mav_type, autopilot=autopilot, base_mode=base_mode, custom_mode=custom_mode,
         system_status=4, mavlink_version=3)


def test_snapshot_decodes_units_and_px4_mode():
    store = TelemetryStore()
    feed = Feed(store)
    heartbeat(feed)
    feed("GLOBAL_POSITION_INT", time_boot_ms=1, lat=473977419, lon=85455938, alt=493500, relative_alt=5500,
         vx=300, vy=-400, vz=10, hdg=9050)
    feed("ATTITUDE", time_boot_ms=1, roll=0.1, pitch=-0.2, yaw=1.5, rollspeed=0, pitchspeed=0, yawspeed=0)
    feed("GPS_RAW_INT", time_usec=1, fix_type=3, lat=1, lon=2, alt=3, eph=85, epv=100, vel=0, cog=0,
         satellites_visible=13)
    feed("EXTENDED_SYS_STATE", vtol_state=0, landed_state=2)
    feed("MISSION_CURRENT", seq=2, total=5, mission_state=3, mission_mode=1)
    feed("MISSION_ITEM_REACHED", seq=1)
    snap = store.snapshot(1, 1.0)
    assert snap.mode == "MISSION" and snap.armed
    assert snap.lat_deg == pytest.approx(47.3977419) and snap.lon_deg == pytest.approx(8.5455938)
    assert snap.alt_rel_m == pytest.approx(5.5) and snap.alt_amsl_m == pytest.approx(493.5)
    assert snap.heading_deg == pytest.approx(90.5)
    assert snap.vel_ned_mps == pytest.approx((3.0, -4.0, 0.1))
    assert snap.groundspeed_mps == pytest.approx(5.0)
    assert snap.roll_rad == pytest.approx(0.1)
    assert snap.gps.fix_type == 3 and snap.gps.satellites == 13 and snap.gps.hdop == pytest.approx(0.85)
    assert snap.landed_state_name == "IN_AIR"
    assert (snap.mission.current_seq, snap.mission.total, snap.mission.state_name) == (2, 5, "ACTIVE")
    assert snap.mission.last_reached_seq == 1
    assert store.vehicles() == [1]


@pytest.mark.parametrize("mode", modes.PX4_MODES)
def test_every_px4_mode_round_trips_through_custom_mode(mode):
    assert modes.mode_name(12, 1, mode.custom_mode) == mode.name
    assert modes.mode_from_name(mode.px4_name) == mode


def test_the_mode_table_agrees_with_pymavlinks_px4_map_and_interpret_px4_mode():
    """pymavlink's table is the cross-check (13 of our 20 modes, so it cannot replace ours)."""
    from pymavlink import mavutil

    for name, (_, main, sub) in mavutil.px4_map.items():
        if name == "RTGS":  # AUTO.RTGS (sub 7) left PX4 long ago
            continue
        mode = modes.mode_from_name(name)  # MAVProxy's names (LOITER, FOLLOWME) work too
        assert (mode.main, mode.sub) == (main, sub), name
    for mode in modes.PX4_MODES:
        theirs = mavutil.interpret_px4_mode(0, mode.custom_mode)
        if theirs != "UNKNOWN" and (mode.main, mode.sub) != (3, 1) and (mode.main, mode.sub) != (3, 2):
            assert modes.mode_from_name(theirs) == mode, (mode, theirs)


def test_mode_aliases_and_unknown_mode():
    assert modes.mode_from_name("auto.loiter").name == "HOLD"
    assert modes.mode_from_name("return").name == "RTL"
    with pytest.raises(ValueError, match="unknown flight mode 'warp'"):
        modes.mode_from_name("warp")
    assert modes.mode_name(3, 1, 5) == "CUSTOM(5)"


def test_unknown_values_are_none_not_nan():
    store = TelemetryStore()
    feed = Feed(store)
    heartbeat(feed, base_mode=1)
    feed("ATTITUDE", time_boot_ms=1, roll=float("nan"), pitch=0, yaw=0, rollspeed=0, pitchspeed=0, yawspeed=0)
    feed("SYS_STATUS", onboard_control_sensors_present=0, onboard_control_sensors_enabled=0,
         onboard_control_sensors_health=0, load=0, voltage_battery=65535, current_battery=-1,
         battery_remaining=-1, drop_rate_comm=0, errors_comm=0, errors_count1=0, errors_count2=0,
         errors_count3=0, errors_count4=0)
    snap = store.snapshot(1, 0.0)
    assert snap.roll_rad is None and not snap.armed
    assert snap.battery.voltage_v is None and snap.battery.remaining_pct is None
    assert snap.lat_deg is None and snap.gps is None and snap.estimator is None


def test_battery_from_sys_status():
    store = TelemetryStore()
    Feed(store)("SYS_STATUS", onboard_control_sensors_present=0, onboard_control_sensors_enabled=0,
                onboard_control_sensors_health=0, load=0, voltage_battery=16100, current_battery=950,
                battery_remaining=76, drop_rate_comm=0, errors_comm=0, errors_count1=0, errors_count2=0,
                errors_count3=0, errors_count4=0)
    bat = store.snapshot(1, 0.0).battery
    assert (bat.voltage_v, bat.current_a, bat.remaining_pct) == pytest.approx((16.1, 9.5, 76.0))


def test_companion_heartbeat_does_not_overwrite_vehicle_mode():
    store = TelemetryStore()
    heartbeat(Feed(store, compid=1))
    heartbeat(Feed(store, compid=191), mav_type=18, autopilot=8, custom_mode=0, base_mode=0)
    assert store.snapshot(1, 0.0).mode == "MISSION"


def test_statustext_log_keeps_severity_and_reassembles_chunks():
    store = TelemetryStore(TelemetryConfig(statustext_len=3))
    feed = Feed(store)
    feed("STATUSTEXT", 1.0, severity=4, text="Low battery")
    long_text = "x" * 50
    feed("STATUSTEXT", 2.0, severity=3, text=long_text, id=7, chunk_seq=0)
    feed("STATUSTEXT", 2.1, severity=3, text="tail", id=7, chunk_seq=1)
    texts = store.snapshot(1, 3.0).statustexts
    assert [(t.severity_name, t.text) for t in texts] == [("WARNING", "Low battery"), ("ERROR", long_text + "tail")]
    for i in range(5):
        feed("STATUSTEXT", 4.0 + i, severity=6, text=f"n{i}")
    assert [t.text for t in store.snapshot(1, 9.0).statustexts] == ["n2", "n3", "n4"]


def test_histories_are_bounded_ring_buffers():
    store = TelemetryStore(TelemetryConfig(history_len=10))
    feed = Feed(store)
    for i in range(25):
        feed("NAMED_VALUE_FLOAT", i * 0.2, time_boot_ms=i, name="gps_p_tr", value=i / 10)
        feed("ESTIMATOR_STATUS", i * 0.2, time_usec=i, flags=831, vel_ratio=0.1, pos_horiz_ratio=0.2,
             pos_vert_ratio=0.3, mag_ratio=0.4, hagl_ratio=0, tas_ratio=0, pos_horiz_accuracy=1,
             pos_vert_accuracy=1)
    t, v = store.history(1, "gps_p_tr")
    assert len(t) == 10 and t[0] == pytest.approx(3.0) and v[-1] == pytest.approx(2.4)
    assert "mag_ratio" in store.history_keys(1)
    assert store.snapshot(1, 5.0).named_values["gps_p_tr"] == pytest.approx(2.4)
    assert store.history(1, "no_such_series")[0].size == 0


def test_latest_message_of_each_type_is_kept():
    store = TelemetryStore()
    feed = Feed(store)
    feed("VFR_HUD", airspeed=0, groundspeed=1.0, heading=0, throttle=0, alt=0, climb=0)
    feed("VFR_HUD", airspeed=0, groundspeed=2.0, heading=0, throttle=0, alt=0, climb=0)
    assert store.latest(1, "VFR_HUD").groundspeed == 2.0
    assert store.snapshot(1, 0.0).message_counts["VFR_HUD"] == 2
    assert store.latest(2, "VFR_HUD") is None and store.snapshot(2, 0.0) is None


def test_ingest_handles_20000_messages_per_second_on_one_core():
    from groundnav.bench.telemetry import measure_telemetry_ingest

    figures = measure_telemetry_ingest()
    assert figures["telemetry_ingest_msgs_per_s"] >= 20_000
    assert math.isfinite(figures["telemetry_snapshot_us"])


def test_non_finite_values_never_enter_histories_or_named_values():
    store = TelemetryStore()
    feed = Feed(store)
    feed("NAMED_VALUE_FLOAT", 0.0, time_boot_ms=0, name="baro_tr", value=0.3)
    feed("NAMED_VALUE_FLOAT", 0.1, time_boot_ms=1, name="baro_tr", value=float("nan"))
    feed("ATTITUDE", 0.1, time_boot_ms=1, roll=float("inf"), pitch=0, yaw=0, rollspeed=0, pitchspeed=0, yawspeed=0)
    assert list(store.history(1, "baro_tr")[1]) == pytest.approx([0.3])
    assert store.history(1, "roll_rad")[0].size == 0
    assert "baro_tr" not in store.snapshot(1, 0.2).named_values


def test_statustext_reassembly_is_bounded_per_vehicle():
    from groundnav.model.telemetry import STATUSTEXT_PENDING_MAX

    store = TelemetryStore()
    feed = Feed(store)
    for chunk_id in range(1, 2001):  # hostile: first chunks only, each with a fresh id (all kept before)
        feed("STATUSTEXT", 1.0, severity=6, text="h" * 50, id=chunk_id, chunk_seq=0)
    assert len(store._vehicles[1].chunks) == STATUSTEXT_PENDING_MAX
    # evicted texts are shown as received, not silently dropped; the log itself stays bounded
    texts = store.snapshot(1, 1.0).statustexts
    assert len(texts) == store.config.statustext_len and texts[-1].text == "h" * 50


def test_unfinished_statustext_is_shown_after_the_timeout_and_components_do_not_mix():
    from groundnav.model.telemetry import STATUSTEXT_TIMEOUT_S

    store = TelemetryStore()
    autopilot, camera = Feed(store, compid=1), Feed(store, compid=100)
    autopilot("STATUSTEXT", 1.0, severity=2, text="a" * 50, id=9, chunk_seq=0)
    camera("STATUSTEXT", 1.0, severity=6, text="c" * 50, id=9, chunk_seq=0)
    camera("STATUSTEXT", 1.1, severity=6, text="end", id=9, chunk_seq=1)
    assert [t.text for t in store.snapshot(1, 1.2).statustexts] == ["c" * 50 + "end"]
    autopilot("STATUSTEXT", 1.0 + STATUSTEXT_TIMEOUT_S + 0.1, severity=6, text="next")  # the last chunk was lost
    texts = store.snapshot(1, 9.0).statustexts
    assert [(t.severity_name, t.text) for t in texts[1:]] == [("CRITICAL", "a" * 50), ("INFO", "next")]
    assert store._vehicles[1].chunks == {}
