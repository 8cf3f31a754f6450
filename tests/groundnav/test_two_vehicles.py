"""Two vehicles flown at once from one groundnav (issue 17).

Two of vehicle_sim's real endpoints (system ids 1 and 2, each a Runner around a scripted
flight computer in its own thread) both push to the one UDP port groundnav listens on, as
two ``vehicle-sim run --sysid 1|2 --gcs udpout:...`` processes do; one `LiveSession` switches
between them and flies each through its own mission to its end, judged on the vehicles' truth.
"""

from __future__ import annotations

import io
import math
import threading
import time

import pytest

from groundnav.config import load_config, with_overrides
from groundnav.link import messages as mav
from groundnav.model.mission import Mission, waypoint
from groundnav.station import Station
from groundnav.ui.commands import Command
from groundnav.ui.live import LiveSession
from groundnav.ui.views import StatusView
from groundnav.ui.widgets.status_line import status_text
from tests.groundnav.ui.test_live_session import Reply as _Reply
from tests.groundnav.ui.test_live_session import wait_for as _wait
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle, geodetic_to_ned
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url


@pytest.fixture
def fleet():
    """A LiveSession listening on one port and vehicles 1 and 2 pushing to it: (session, {sysid: vehicle})."""
    config = with_overrides(load_config(None), link={"url": "udpin:127.0.0.1:0"}, log={"enabled": False})
    session = LiveSession(Station.open(config, log_name="fleet"))
    port = session.station.link.local_address[1]
    vehicles, stops, threads, links = {}, [], [], []
    for sysid in (1, 2):
        vehicle = ScriptedVehicle(speed_mps=20.0)
        link = Link(parse_url(f"udpout:127.0.0.1:{port}"))
        runner = Runner(vehicle, [link], [LinkKind.GCS], 1.0, io.StringIO(), system_id=sysid)
        stop = threading.Event()
        thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
        thread.start()
        vehicles[sysid], links = vehicle, [*links, link]
        stops.append(stop)
        threads.append(thread)
    yield session, vehicles
    for stop in stops:
        stop.set()
    for thread in threads:
        thread.join(timeout=5)
    for link in links:
        link.close()
    session.close()


def _mission(n: int, north_deg: float, east_deg: float) -> Mission:
    return Mission(items=tuple(
        waypoint(HOME_LAT_DEG + (i + 1) * north_deg, HOME_LON_DEG + (i + 1) * east_deg, 10.0) for i in range(n)
    ))  # fmt: skip


def test_each_of_two_vehicles_on_one_port_flies_its_own_mission_to_its_end(fleet):
    session, vehicles = fleet
    assert _wait(lambda: session.vehicles() == [1, 2], 20.0)
    missions = {1: _mission(3, 1.5e-4, 0.0), 2: _mission(4, 0.0, 1.5e-4)}
    for sysid, mission in missions.items():
        assert session.select_vehicle(sysid).ok
        upload = _Reply()
        session.upload_mission(mission, lambda _f: None, upload)
        assert upload.done.wait(30) and upload.outcome.ok, upload.outcome
        assert len(vehicles[sysid].items) == len(mission.items)  # reached the one it was meant for
        for command in (Command("arm", "arm"), Command("mission_start", "mission start")):
            reply = _Reply()
            session.run_command(command, reply)
            assert reply.done.wait(15) and reply.outcome.ok, (command, reply.outcome)
    ok = _wait(lambda: all(len(v.reached) == len(missions[s].items) for s, v in vehicles.items()), 40.0)
    assert ok, [(v.reached, v.pos, v.mode, v.armed, v.mission_state, v.mission_seq, v.target) for v in vehicles.values()]
    for sysid, vehicle in vehicles.items():
        last = missions[sysid].items[-1]
        n, e, _ = geodetic_to_ned(last.lat_deg, last.lon_deg, 0.0)
        assert math.hypot(vehicle.pos[0] - n, vehicle.pos[1] - e) < 3.5  # truth: at its own last waypoint
        assert vehicle.reached == list(range(len(missions[sysid].items)))
    # groundnav's per-vehicle view: the status line names the vehicle, the WP count is its own mission's
    for sysid, mission in missions.items():
        assert session.select_vehicle(sysid).ok
        assert _wait(lambda: session.snapshot().status.wp_total == len(mission.items), 20.0)
        status = session.snapshot().status
        assert (status.sysid, status.vehicles) == (sysid, 2)
        assert f"SYS {sysid} of 2" in status_text(status).plain
        assert session.snapshot().map.current_wp == len(mission.items) - 1


def test_next_vehicle_wraps_and_parameters_stay_with_their_vehicle(fleet):
    session, vehicles = fleet
    vehicles[2].params.set("MIS_TAKEOFF_ALT", 7.5)
    assert _wait(lambda: session.vehicles() == [1, 2], 20.0)
    assert session.sysid == 1
    link = session.station.link
    link.send(mav.make("PARAM_REQUEST_READ", target_system=2, target_component=1, param_id=b"MIS_TAKEOFF_ALT", param_index=-1))
    time.sleep(0.5)
    assert session.snapshot().params == ()  # vehicle 2's answer is parked with vehicle 2
    assert session.next_vehicle().text == "following vehicle 2 (2 heard)"
    assert {p.name: p.value for p in session.snapshot().params}["MIS_TAKEOFF_ALT"] == pytest.approx(7.5)
    assert session.next_vehicle().ok and session.sysid == 1  # wraps round
    assert session.snapshot().params == ()
    assert not session.select_vehicle(9).ok


def test_one_vehicle_status_line_does_not_name_it():
    assert "SYS" not in status_text(StatusView(sysid=1, vehicles=1)).plain
