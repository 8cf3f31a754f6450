"""Sync on connect (issue 17): the mission a vehicle holds is downloaded when it is first heard."""

from __future__ import annotations

import io
import threading
from dataclasses import replace

import pytest

from groundnav.config import Config, load_config, with_overrides
from groundnav.model.geofence import (
    SYS_STATUS_GEOFENCE,
    FenceCircle,
    FencePolygon,
    GeoFence,
    RallyPoint,
    RallyPoints,
    fence_breached,
    fence_items,
    rally_items,
)
from groundnav.model.mission import Mission, MissionType, waypoint
from groundnav.protocol.mission import MissionUpload
from groundnav.station import Station
from groundnav.ui.app import GroundnavApp
from groundnav.ui.live import LiveSession
from groundnav.ui.views import LINK_OK, MapView, Snapshot, StatusView
from groundnav.ui.widgets.confirm import ConfirmDialog
from groundnav.ui.widgets.local_map import map_text
from tests.groundnav.ui.fakes import ScriptedSession
from tests.groundnav.ui.test_live_session import wait_for
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url

ITEMS = tuple(waypoint(HOME_LAT_DEG + i * 1e-4, HOME_LON_DEG, 10.0 + i) for i in range(5))

FENCE = GeoFence(polygons=(FencePolygon(True, ((47.3970, 8.5450), (47.3970, 8.5465), (47.3985, 8.5465))),),
                 circles=(FenceCircle(False, 47.3978, 8.5457, 12.0),))  # fmt: skip
RALLY = RallyPoints((RallyPoint(47.3980, 8.5452, 15.0),))


@pytest.fixture
def vehicle():
    return ScriptedVehicle()


@pytest.fixture
def vehicle_url(vehicle):
    link = Link(parse_url("udpin:127.0.0.1:0"))
    runner = Runner(vehicle, [link], [LinkKind.GCS], 1.0, io.StringIO())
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
        own = dict(own_system=link.source_system, own_component=link.source_component)
        assert station.run(MissionUpload(ITEMS, 1, 1, **own), timeout_s=30.0).ok
        assert station.run(MissionUpload(fence_items(FENCE), 1, 1, MissionType.FENCE, **own), timeout_s=30.0).ok
        assert station.run(MissionUpload(rally_items(RALLY), 1, 1, MissionType.RALLY, **own), timeout_s=30.0).ok
    session = LiveSession(Station.open(with_overrides(load_config(None), link={"url": vehicle_url}, log={"enabled": False}), "sync"))
    try:
        assert wait_for(lambda: session.snapshot().vehicle_mission_seq == 1, 20.0)
        snap = session.snapshot()
        assert [(round(i.lat_deg * 1e7), i.alt_m) for i in snap.vehicle_mission.items] == [
            (round(i.lat_deg * 1e7), i.alt_m) for i in ITEMS
        ]
        fence, rally = snap.vehicle_mission.fence, snap.vehicle_mission.rally  # the three lists, as one plan
        assert [len(p.vertices) for p in fence.polygons] == [3] and [c.radius_m for c in fence.circles] == [12.0]
        assert [round(p.lat_deg * 1e7) for p in rally.points] == [round(RALLY.points[0].lat_deg * 1e7)]
        assert not snap.status.fence_breached and not snap.map.fence_breached
    finally:
        session.close()


class BreachingVehicle(ScriptedVehicle):
    """A vehicle whose SYS_STATUS says its geofence is in force and breached."""

    def snapshot(self):
        return replace(super().snapshot(), fence_enabled=True, fence_breached=True)


@pytest.mark.parametrize("vehicle", [BreachingVehicle()])
def test_the_session_reads_a_breach_from_sys_status(vehicle_url):
    session = LiveSession(Station.open(with_overrides(load_config(None), link={"url": vehicle_url}, log={"enabled": False}), "breach"))
    try:
        assert wait_for(lambda: session.snapshot().status.fence_breached, 10.0)
        assert session.snapshot().map.fence_breached  # home or not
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



async def test_a_synced_fence_and_rally_points_reach_the_planner_and_the_fly_map_and_a_breach_shows():
    home = dict(home_lat_deg=47.3977419, home_lon_deg=8.5455938)
    snap = replace(_synced(), vehicle_mission=Mission(items=ITEMS, fence=FENCE, rally=RALLY), map=MapView(**home))
    session = ScriptedSession(snap)
    app = GroundnavApp(session=session, refresh_period_s=3600.0)
    async with app.run_test(size=(140, 40)) as pilot:
        app.poll()
        await pilot.pause()
        assert app.plan.editor.mission.fence == FENCE and app.plan.editor.mission.rally == RALLY
        view = app._fly_map(app.snapshot)
        assert [inclusion for inclusion, _ in view.fence_polygons_ne_m] == [True]
        (circle,) = view.fence_circles_ne_m
        assert circle[0] is False and circle[3] == 12.0 and len(view.rally_ne_m) == 1
        drawn = map_text(view, 60, 20).plain
        assert "R" in drawn and "fence: green keep in, red keep out" in drawn and "FENCE BREACH" not in drawn
        breached = replace(snap, status=replace(snap.status, fence_breached=True),
                           map=replace(snap.map, fence_breached=True))  # fmt: skip
        session.snap = breached
        app.poll()
        await pilot.pause()
        assert "FENCE BREACH" in str(app.status_line.render())
        assert "FENCE BREACH" in map_text(app._fly_map(app.snapshot), 60, 20).plain


def test_sys_status_geofence_bit_means_breach_only_when_enabled_and_unhealthy():
    bit = SYS_STATUS_GEOFENCE
    assert fence_breached(bit, bit, 0)
    assert not fence_breached(bit, bit, bit)  # in force, healthy
    assert not fence_breached(0, 0, 0)  # no fence: PX4 leaves the bit out
    assert not fence_breached(bit, 0, 0)  # present, disabled
