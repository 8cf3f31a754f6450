"""`LiveSession` on a real link to a scripted vehicle: views, commands, parameters, link events."""

import threading
import time

import pytest

from groundnav.config import load_config, with_overrides
from groundnav.link import messages as mav
from groundnav.protocol.params import int32_to_wire
from groundnav.station import Station
from groundnav.ui.commands import parse_command
from groundnav.ui.live import LiveSession
from groundnav.ui.views import LINK_LOST, LINK_OK

from tests.groundnav.link_fake_vehicle import FakeVehicle


def open_session(vehicle: FakeVehicle) -> LiveSession:
    config = with_overrides(load_config(None), link={"url": vehicle.url, "heartbeat_timeout_s": 0.6},
                            log={"enabled": False})
    return LiveSession(Station.open(config, log_name="test"))


def wait_for(predicate, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


class Reply:
    """Collects a callback's outcome from the request thread."""

    def __init__(self) -> None:
        self.done = threading.Event()
        self.outcome = None

    def __call__(self, outcome, *rest) -> None:
        self.outcome = outcome
        self.done.set()


def test_snapshot_views_show_the_vehicle_state():
    with FakeVehicle(gps_test_ratio=1.8) as vehicle:
        session = open_session(vehicle)
        try:
            assert wait_for(lambda: session.snapshot().status.gps_fix_type == 3)
            vehicle.send(mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_inn", value=0.7))
            vehicle.send(mav.make("STATUSTEXT", severity=4, text="Arming denied: GPS fix too low"))
            assert wait_for(lambda: session.snapshot().health.arming_reasons)
            snap = session.snapshot()
            s = snap.status
            assert (s.link_state, s.mode, s.armed, s.satellites) == (LINK_OK, "HOLD", False, 14)
            assert s.battery_v == pytest.approx(16.1) and s.battery_pct == 76
            assert s.estimator_grade == "red"  # gps_p_tr 1.8
            assert snap.flight.alt_rel_m == pytest.approx(5.5)
            rows = {r.name: r for r in snap.health.ratios}
            assert rows["GPS position"].value == pytest.approx(1.8) and rows["GPS position"].detail == "gps_p_tr 1.80"
            # one row per source, QGC's estimator panel first; no airspeed on a vehicle without the sensor
            assert [r.name for r in snap.health.ratios][:5] == ["Velocity", "Horizontal position", "Vertical position",
                                                                "Magnetometer", "Height above ground"]
            assert "Airspeed" not in rows and "tas_ratio" not in " ".join(r.detail for r in snap.health.ratios)
            assert any("rejected" in f for f in snap.health.findings)
            assert dict(snap.health.innovations)["gps_p_inn"][-1] == pytest.approx(0.7)
            assert snap.health.arming_reasons == ("Arming denied: GPS fix too low",)
            assert snap.messages[-1].text == "Arming denied: GPS fix too low" and snap.message_count == 1
            assert snap.map.vehicle_ne_m == (0.0, 0.0) and snap.map.track_ne_m
        finally:
            session.close()


def test_commands_report_the_vehicle_ack():
    with FakeVehicle(command_results={176: 1}) as vehicle:  # mode changes TEMPORARILY_REJECTED
        session = open_session(vehicle)
        try:
            assert wait_for(lambda: session.sysid is not None)
            arm, mode = Reply(), Reply()
            session.run_command(parse_command("arm"), arm)
            session.run_command(parse_command("mode auto"), mode)
            assert arm.done.wait(5) and mode.done.wait(5)
            assert arm.outcome.ok and "ACCEPTED" in arm.outcome.text
            assert not mode.outcome.ok and "TEMPORARILY_REJECTED" in mode.outcome.text
            assert wait_for(lambda: session.snapshot().status.armed)
        finally:
            session.close()


def test_parameters_arrive_bytewise_and_a_set_is_confirmed_by_its_echo():
    with FakeVehicle() as vehicle:
        session = open_session(vehicle)
        try:
            assert wait_for(lambda: session.sysid is not None)
            vehicle.send(mav.make("PARAM_VALUE", param_id="SYS_AUTOSTART", param_value=int32_to_wire(4001),
                                  param_type=6, param_count=2, param_index=0))
            vehicle.send(mav.make("PARAM_VALUE", param_id="MPC_XY_CRUISE", param_value=2.0,
                                  param_type=9, param_count=2, param_index=1))
            assert wait_for(lambda: len(session.snapshot().params) == 2)
            params = {p.name: p for p in session.snapshot().params}
            assert params["SYS_AUTOSTART"].value == 4001 and params["SYS_AUTOSTART"].is_int
            reply = Reply()
            session.set_param("MPC_XY_CRUISE", 3.0, reply)
            assert wait_for(lambda: any(m.get_type() == "PARAM_SET" for m in vehicle.received))
            vehicle.send(mav.make("PARAM_VALUE", param_id="MPC_XY_CRUISE", param_value=3.0,
                                  param_type=9, param_count=2, param_index=1))
            assert reply.done.wait(5) and reply.outcome.ok and "echoed 3" in reply.outcome.text
        finally:
            session.close()


def test_link_loss_and_regain_are_urgent_events():
    with FakeVehicle() as vehicle:
        session = open_session(vehicle)
        events = []
        session.set_urgent_handler(events.append)
        try:
            assert wait_for(lambda: session.snapshot().status.link_state == LINK_OK)
            vehicle.heartbeats_enabled.clear()
            assert wait_for(lambda: any(e.link_state == LINK_LOST for e in events))
            assert session.snapshot().status.link_state == LINK_LOST
            vehicle.heartbeats_enabled.set()
            assert wait_for(lambda: events[-1].link_state == LINK_OK)
            assert "regained" in events[-1].line.text
        finally:
            session.close()


def test_requests_without_a_vehicle_fail_with_a_reason():
    with FakeVehicle(heartbeat_hz=0.001, telemetry=False) as vehicle:
        session = open_session(vehicle)
        try:
            reply = Reply()
            session.run_command(parse_command("arm"), reply)
            assert reply.done.wait(1) and not reply.outcome.ok and "no vehicle" in reply.outcome.text
        finally:
            session.close()


def test_a_downloaded_mission_takes_its_plan_speeds_from_the_vehicle_cruise_speed():
    from groundnav.model.mission import MavCmd, MissionItem, MissionType
    from groundnav.protocol.mission_server import MissionServer

    server = MissionServer()
    server.lists[MissionType.MISSION] = tuple(
        MissionItem(command=MavCmd.NAV_WAYPOINT, frame=3, lat_deg=47.3977 + 1e-4 * i, lon_deg=8.5456, alt_m=10.0)
        for i in range(3)
    )
    with FakeVehicle(mission_server=server, params={"MPC_XY_CRUISE": 2.5}) as vehicle:
        session = open_session(vehicle)
        try:
            assert wait_for(lambda: session.sysid is not None)
            got = {}

            def done(outcome, mission):
                got["outcome"], got["mission"] = outcome, mission

            session.download_mission(lambda fraction: None, done)
            assert wait_for(lambda: "mission" in got, timeout_s=10.0)
            meta = got["mission"].meta
            assert got["outcome"].ok and (meta.cruise_speed_mps, meta.hover_speed_mps) == (2.5, 2.5)  # was 15 / 5
        finally:
            session.close()


def test_the_planner_uploads_and_downloads_mission_fence_and_rally():
    from groundnav.protocol.mission_server import MissionServer
    from tests.groundnav.test_cli_mission import QGC_FENCE_PLAN, assert_same_fence_and_rally

    server = MissionServer()
    with FakeVehicle(mission_server=server) as vehicle:
        session = open_session(vehicle)
        try:
            assert wait_for(lambda: session.sysid is not None)
            up = Reply()
            session.upload_mission(QGC_FENCE_PLAN, lambda fraction: None, up)
            assert up.done.wait(10) and up.outcome.ok, up.outcome
            assert [part.split(":")[0] for part in up.outcome.text.split("; ")] == ["mission", "fence", "rally"]
            assert [len(server.lists[k]) for k in (0, 1, 2)] == [2, 5, 2]
            down = Reply()
            got = []
            session.download_mission(lambda fraction: None, lambda outcome, mission: (got.append(mission), down(outcome)))
            assert down.done.wait(10) and down.outcome.ok, down.outcome
            assert_same_fence_and_rally(QGC_FENCE_PLAN, got[0])
        finally:
            session.close()
