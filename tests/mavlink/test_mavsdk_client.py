"""The endpoint against the real client: MAVSDK 4.1 over loopback UDP, scripted vehicle
(mission, action, telemetry, params, info; geofence and rally through MissionRaw and Geofence).

Each test runs the real-time `Runner` in a thread (the same loop `vehicle-sim
run` uses) with the scripted kinematic vehicle, so these check the MAVLink
behaviour MAVSDK depends on (docs/mavlink-interface.md, "What a client sees") independently of
the flight dynamics.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import json
import math
import socket
import threading
from dataclasses import dataclass, replace

import pytest
from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, System
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError, ActionResult
from mavsdk.asyncio.plugins.geofence import GeofenceAsync
from mavsdk.asyncio.plugins.info import InfoAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError
from mavsdk.asyncio.plugins.telemetry import FixType, FlightMode, LandedState, TelemetryAsync
from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon
from mavsdk.plugins.mission_raw import MissionItem as RawItem

from vehicle_sim.autopilot.params import PARAMS
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle, ned_to_geodetic
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url


@dataclass
class Drone:
    vehicle: ScriptedVehicle
    system: System
    stop: threading.Event
    thread: threading.Thread
    telemetry: TelemetryAsync
    action: ActionAsync
    mission: MissionAsync
    param: ParamAsync
    info: InfoAsync
    mission_raw: MissionRawAsync
    geofence: GeofenceAsync


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
async def drone():
    port = _free_udp_port()
    vehicle = ScriptedVehicle()
    link = Link(parse_url(f"udpout:127.0.0.1:{port}"))
    runner = Runner(vehicle, [link], [LinkKind.API], 1.0, io.StringIO())
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=10.0)
        assert system is not None
        plugins = (TelemetryAsync(system), ActionAsync(system), MissionAsync(system),
                   ParamAsync(system), InfoAsync(system), MissionRawAsync(system), GeofenceAsync(system))  # fmt: skip
        yield Drone(vehicle, system, stop, thread, *plugins)
        stop.set()
        thread.join(timeout=5)
        # Plugins must go before Mavsdk: one garbage-collected on an executor
        # thread while Mavsdk is destroyed crashes the native library.
        for plugin in plugins:
            plugin.destroy()
    link.close()


async def _until(predicate, timeout_s: float, what: str) -> None:
    async def poll():
        while not await predicate():
            await asyncio.sleep(0.1)

    try:
        await asyncio.wait_for(poll(), timeout_s)
    except TimeoutError:
        raise AssertionError(f"timed out waiting for {what}") from None


async def test_mavsdk_sees_a_px4_quadrotor_with_our_version(drone):
    assert await drone.system.autopilot_type() == Autopilot.PX4
    info = drone.info

    async def has_version():
        try:
            v = await info.get_version()
        except Exception:
            return False
        return (v.flight_sw_major, v.flight_sw_minor, v.flight_sw_patch) == (0, 1, 0)

    await _until(has_version, 10.0, "AUTOPILOT_VERSION")


async def test_health_is_all_ok_with_home_and_3d_fix_on_the_ground(drone):
    t = drone.telemetry
    await _until(t.health_all_ok, 10.0, "health_all_ok")
    assert (await t.health()).is_armable
    home = await t.home()
    assert abs(home.latitude_deg - HOME_LAT_DEG) < 1e-6 and abs(home.longitude_deg - HOME_LON_DEG) < 1e-6
    assert (await t.gps_info()).fix_type == FixType.FIX_3D
    assert await t.landed_state() == LandedState.ON_GROUND


async def test_failing_prearm_makes_arm_raise_command_denied(drone):
    drone.vehicle.prearm_ok = False

    async def not_armable():
        return not (await drone.telemetry.health()).is_armable

    await _until(not_armable, 3.0, "is_armable False")
    with pytest.raises(ActionError) as err:
        await drone.action.arm()
    assert err.value.result == ActionResult.COMMAND_DENIED


async def test_set_takeoff_altitude_then_takeoff_holds_at_that_altitude(drone):
    a, t = drone.action, drone.telemetry
    await a.set_takeoff_altitude(10.0)
    assert await a.get_takeoff_altitude() == pytest.approx(10.0)
    await _until(t.health_all_ok, 10.0, "health")
    drone.vehicle.speed_mps = 2.0  # 5 s in TAKEOFF
    await a.arm()
    await a.takeoff()
    await _until(lambda: _mode_is(t, FlightMode.TAKEOFF), 4.0, "TAKEOFF mode")
    await _until(lambda: _mode_is(t, FlightMode.HOLD), 15.0, "HOLD after takeoff")
    assert (await t.position()).relative_altitude_m == pytest.approx(10.0, abs=0.5)
    assert await t.in_air()


async def _mode_is(t: TelemetryAsync, mode: FlightMode) -> bool:
    return await t.flight_mode() == mode


def _plan(n: int = 5) -> MissionPlan:
    items = []
    for i in range(n):
        lat, lon, _ = ned_to_geodetic(25.0 * (i + 1), 0.0, 0.0)
        items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=10.0,
                                 speed_m_s=math.nan, is_fly_through=True, acceptance_radius_m=3.0))  # fmt: skip
    return MissionPlan(items)


async def test_mission_upload_download_round_trips_and_flies_to_finished(drone):
    mission = drone.mission
    plan = _plan()
    await _until(drone.telemetry.health_all_ok, 10.0, "health")
    await mission.upload_mission(plan)
    down = await mission.download_mission()
    assert len(down.mission_items) == 5
    for sent, got in zip(plan.mission_items, down.mission_items):
        assert got.latitude_deg == pytest.approx(sent.latitude_deg, abs=1e-7)
        assert got.longitude_deg == pytest.approx(sent.longitude_deg, abs=1e-7)
        assert got.acceptance_radius_m == pytest.approx(3.0)
    drone.vehicle.speed_mps = 25.0
    await drone.action.arm()
    await mission.start_mission()
    await _until(lambda: _mode_is(drone.telemetry, FlightMode.MISSION), 3.0, "MISSION mode")
    await _until(mission.is_mission_finished, 20.0, "mission finished")
    progress = await mission.mission_progress()
    assert (progress.current, progress.total) == (5, 5)


async def test_params_list_with_types_and_int_set_round_trips_bytewise(drone):
    param = drone.param
    all_params = await param.get_all_params()
    ints = {p.name: p.value for p in all_params.int_params}
    floats = {p.name: p.value for p in all_params.float_params}
    assert ints["SYS_AUTOSTART"] == 4001 and floats["MIS_TAKEOFF_ALT"] == pytest.approx(5.0)
    assert len(ints) + len(floats) == len(list(drone.vehicle.params))
    await param.set_param_int("SYS_AUTOSTART", 4010)
    assert await param.get_param_int("SYS_AUTOSTART") == 4010
    with pytest.raises(ParamError):
        await param.set_param_float("SYS_AUTOSTART", 1.0)  # wrong type
    with pytest.raises(ParamError):
        await param.set_param_float("MIS_TAKEOFF_ALT", 5000.0)  # out of range
    assert drone.vehicle.params["MIS_TAKEOFF_ALT"] == 5.0


async def test_stopping_heartbeats_disconnects_within_3_5_s(drone):
    async with contextlib.aclosing(drone.system.is_connected_state()) as states:
        drone.stop.set()
        drone.thread.join(timeout=5)

        async def wait_disconnected():
            async for connected in states:
                if not connected:
                    return

        await asyncio.wait_for(wait_disconnected(), 3.5 + 1.0)  # 1 s of slack for the last heartbeat


async def test_pause_set_current_and_resume_continue_from_the_chosen_item(drone):
    mission = drone.mission
    await _until(drone.telemetry.health_all_ok, 10.0, "health")
    await mission.upload_mission(_plan())
    drone.vehicle.speed_mps = 2.0
    await drone.action.arm()
    await mission.start_mission()
    await _until(lambda: _mode_is(drone.telemetry, FlightMode.MISSION), 3.0, "MISSION mode")
    await mission.pause_mission()
    await _until(lambda: _mode_is(drone.telemetry, FlightMode.HOLD), 3.0, "HOLD on pause")
    await mission.set_current_mission_item(3)
    assert drone.vehicle.mission_seq == 3
    await mission.start_mission()
    await _until(lambda: _mode_is(drone.telemetry, FlightMode.MISSION), 3.0, "MISSION again")
    drone.vehicle.speed_mps = 40.0
    await _until(mission.is_mission_finished, 20.0, "mission finished")
    assert 3 in drone.vehicle.reached and 1 not in drone.vehicle.reached


async def test_clear_mission_reports_no_mission(drone):
    mission = drone.mission
    await mission.upload_mission(_plan(2))
    await mission.clear_mission()
    assert drone.vehicle.mission() == ()
    assert (await mission.download_mission()).mission_items == []


async def test_gps_fault_clears_global_position_ok_within_2_s(drone):
    t = drone.telemetry
    await _until(t.health_all_ok, 10.0, "health")
    drone.vehicle.health = replace(drone.vehicle.health, gps_ok=False)

    async def gps_bad():
        return not (await t.health()).is_global_position_ok

    await _until(gps_bad, 2.0, "is_global_position_ok False")


async def test_goto_location_repositions_via_command_int(drone):
    await _until(drone.telemetry.health_all_ok, 10.0, "health")
    await drone.action.arm()
    await drone.action.takeoff()
    lat, lon, _ = ned_to_geodetic(40.0, -20.0, 0.0)
    await drone.action.goto_location(lat, lon, 20.0 + 8.0, math.nan)  # 8 m above the 20 m home
    target = drone.vehicle.target
    assert target == pytest.approx((40.0, -20.0, -8.0), abs=0.05)
    assert drone.vehicle.mode.name == "AUTO_LOITER"


# ----- geofence and rally (issue 17): mission_raw and the geofence plugin -----

FENCE, RALLY = 1, 2


def _latlon_e7(n: float, e: float) -> tuple[int, int]:
    lat, lon, _ = ned_to_geodetic(n, e, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def _raw(seq, n, e, command, param1, frame, mission_type, z=0.0):
    x, y = _latlon_e7(n, e)
    return RawItem(seq, frame, command, 0, 1, param1, 0.0, 0.0, 0.0, x, y, z, mission_type)


async def test_mission_raw_uploads_and_downloads_geofence_and_rally_points(drone):
    vehicle, raw = drone.vehicle, drone.mission_raw
    fence = [_raw(i, n, e, 5001, 4.0, 0, FENCE) for i, (n, e) in enumerate([(-50, -50), (-50, 50), (50, 50), (50, -50)])]
    fence.append(_raw(4, 10, 10, 5004, 15.0, 0, FENCE))
    rally = [_raw(0, 30, 0, 5100, 0.0, 3, RALLY, 12.0), _raw(1, -30, 5, 5100, 0.0, 3, RALLY, 20.0)]
    await raw.upload_geofence(fence)
    await raw.upload_rally_points(rally)
    stored = vehicle.plan_items(FENCE)
    assert [(i.command, i.param1, i.x, i.y) for i in stored] == [(m.command, m.param1, m.x, m.y) for m in fence]
    assert [(i.command, i.x, i.y, i.z) for i in vehicle.plan_items(RALLY)] == [(m.command, m.x, m.y, m.z) for m in rally]
    back = await raw.download_geofence()
    assert [(m.command, m.param1, m.x, m.y, m.mission_type) for m in back] == [
        (m.command, m.param1, m.x, m.y, FENCE) for m in fence
    ]
    back = await raw.download_rallypoints()
    assert [(m.command, m.x, m.y, m.z) for m in back] == [(m.command, m.x, m.y, m.z) for m in rally]


async def test_geofence_plugin_uploads_polygons_and_circles(drone):
    vehicle, geofence = drone.vehicle, drone.geofence

    def point(n, e):
        lat, lon, _ = ned_to_geodetic(n, e, 0.0)
        return Point(lat, lon)

    square = Polygon([point(-50, -50), point(-50, 50), point(50, 50), point(50, -50)], FenceType.INCLUSION)
    hole = Polygon([point(0, 0), point(0, 10), point(10, 0)], FenceType.EXCLUSION)
    await geofence.upload_geofence(GeofenceData([square, hole], [Circle(point(20, 20), 8.0, FenceType.EXCLUSION)]))
    stored = vehicle.plan_items(FENCE)
    assert [i.command for i in stored] == [5001] * 4 + [5002] * 3 + [5004]
    assert [i.param1 for i in stored] == [4.0] * 4 + [3.0] * 3 + [8.0]
    back = await geofence.download_geofence()
    assert [len(p.points) for p in back.polygons] == [4, 3]
    assert [c.radius for c in back.circles] == [8.0]
    await geofence.clear_geofence()
    assert vehicle.plan_items(FENCE) == ()


async def test_mavsdk_component_metadata_finds_the_parameter_metadata_via_component_metadata(drone):
    from mavsdk.asyncio.plugins.component_metadata import ComponentMetadataAsync
    from mavsdk.plugins.component_metadata import MetadataType

    plugin = ComponentMetadataAsync(drone.system)
    try:
        updates = plugin.subscribe_metadata_available()
        await plugin.request_autopilot_component()

        async def parameter_update():
            async for update in updates:
                if update.type == MetadataType.PARAMETER:
                    return update

        update = await asyncio.wait_for(parameter_update(), 20.0)
        doc = json.loads(update.json_metadata)
        assert update.compid == 1
        assert {p["name"] for p in doc["parameters"]} == {p.name for p in PARAMS}
        acc = next(p for p in doc["parameters"] if p["name"] == "NAV_ACC_RAD")
        assert (acc["min"], acc["units"]) == (0.05, "m")
        await updates.aclose()
    finally:
        plugin.destroy()
