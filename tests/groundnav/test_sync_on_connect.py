"""Sync on connect (issue 17): the mission a vehicle holds is downloaded when it is first heard."""

from __future__ import annotations

import io
import threading

import pytest

from groundnav.config import Config, load_config, with_overrides
from groundnav.model.mission import Mission, waypoint
from groundnav.protocol.mission import MissionUpload
from groundnav.station import Station
from groundnav.ui.app import GroundnavApp
from groundnav.ui.live import LiveSession
from groundnav.ui.views import LINK_OK, Snapshot, StatusView
from groundnav.ui.widgets.confirm import ConfirmDialog
from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.test_live_session import wait_for
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url

ITEMS = tuple(waypoint(HOME_LAT_DEG + i * 1e-4, HOME_LON_DEG, 10.0 + i) for i in range(5))


@pytest.fixture
def vehicle_url():
    link = Link(parse_url("udpin:127.0.0.1:0"))
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 1.0, io.StringIO())
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    yield f"udpout:127.0.0.1:{link.local_port}"
    stop.set()
    thread.join(timeout=5)
    link.close()


def test_a_vehicle_that_already_has_a_mission_is_synced_when_first_heard(vehicle_url):
    config = with_overrides(Config(), link={"url": vehicle_url}, log={"enabled": False})
    with Station.open(config, log_name="sync") as station:  # someone else flew it before us
        link = station.config.link
        upload = MissionUpload(ITEMS, 1, 1, own_system=link.source_system, own_component=link.source_component)
        assert station.run(upload, timeout_s=30.0).ok
    session = LiveSession(Station.open(with_overrides(load_config(None), link={"url": vehicle_url}, log={"enabled": False}), "sync"))
    try:
        assert wait_for(lambda: session.snapshot().vehicle_mission_seq == 1, 20.0)
        snap = session.snapshot()
        assert [(round(i.lat_deg * 1e7), i.alt_m) for i in snap.vehicle_mission.items] == [
            (round(i.lat_deg * 1e7), i.alt_m) for i in ITEMS
        ]
    finally:
        session.close()


def _synced(items=ITEMS) -> Snapshot:
    return Snapshot(status=StatusView(link_state=LINK_OK, sysid=1, vehicles=1),
                    vehicle_mission=Mission(items=items), vehicle_mission_seq=1)  # fmt: skip


async def test_an_empty_planner_takes_the_synced_mission_and_the_map_shows_it():
    app = GroundnavApp(session=ScriptedSession(_synced()))
    async with app.run_test(size=(140, 40)) as pilot:
        await pilot.pause(0.3)
        assert app.plan.editor.items == ITEMS
        assert app.plan.sync_note() == ""  # the planner knows the vehicle holds exactly this
        assert len(app._fly_map(app.snapshot).waypoints_ne_m) == len(ITEMS)


async def test_a_plan_of_ones_own_is_replaced_only_on_yes():
    own = Mission(items=ITEMS[:2])
    for answer, expected in (("n", ITEMS[:2]), ("y", ITEMS)):
        session = ScriptedSession(Snapshot(status=StatusView(link_state=LINK_OK)))
        app = GroundnavApp(session=session)
        async with app.run_test(size=(140, 40)) as pilot:
            app.plan.set_mission(own, None, dirty=True)  # an unsaved plan
            session.snap = _synced()
            await pilot.pause(0.3)
            assert isinstance(app.screen, ConfirmDialog)
            assert app.plan.editor.items == ITEMS[:2]  # nothing replaced before the answer
            await pilot.press(answer)
            await pilot.pause()
            assert app.plan.editor.items == expected
            await pilot.pause(0.3)
            assert not isinstance(app.screen, ConfirmDialog)  # asked once per sync, not per poll
