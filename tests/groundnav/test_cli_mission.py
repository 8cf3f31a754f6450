"""`groundnav mission ...` end to end against a scripted vehicle running the vehicle-side mission server."""

import math

import pytest

from groundnav import cli
from groundnav.formats.mission_file import load_mission, save_mission
from groundnav.model.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint, RallyPoints
from groundnav.model.mission import MavCmd, MavFrame, Mission, MissionItem, PlanMeta, planned_home, waypoint
from groundnav.protocol.mission_server import MissionServer

from .link_fake_vehicle import FakeVehicle


def run(capsys, *argv):
    code = cli.main([*argv, "--no-log"])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def plan(tmp_path):
    items = tuple(waypoint(47.3977 + i * 1e-4, 8.5456, 10.0 + i) for i in range(12))
    path = tmp_path / "square.plan"
    save_mission(Mission(items=items, planned_home=planned_home(47.3977, 8.5456, 488.0)), path)
    return path, items


def test_upload_then_download_round_trips(capsys, tmp_path, plan):
    path, items = plan
    server = MissionServer()
    with FakeVehicle(mission_server=server) as vehicle:
        code, out, err = run(capsys, "mission", "upload", str(path), "--connect", vehicle.url)
        assert code == 0, err
        assert "accepted" in out and "uploaded 12/12" in err
        assert len(server.lists[0]) == 12
        target = tmp_path / "back.waypoints"
        code, out, err = run(capsys, "mission", "download", str(target), "--connect", vehicle.url)
    assert code == 0, err
    back = load_mission(target)
    assert len(back.items) == 12
    for a, b in zip(items, back.items):
        assert (a.lat_deg, a.lon_deg, a.alt_m) == pytest.approx((b.lat_deg, b.lon_deg, b.alt_m), abs=1e-6)
    assert back.planned_home is not None and back.planned_home.alt_m == pytest.approx(488.0)


def _round_trip(capsys, tmp_path, mission, **vehicle):
    path = tmp_path / "sent.plan"
    save_mission(mission, path)
    with FakeVehicle(mission_server=MissionServer(), **vehicle) as fake:
        assert run(capsys, "mission", "upload", str(path), "--connect", fake.url)[0] == 0
        back = tmp_path / "back.plan"
        code, out, err = run(capsys, "mission", "download", str(back), "--connect", fake.url)
    assert code == 0, err
    return load_mission(path), load_mission(back)


def test_a_downloaded_plan_equals_the_uploaded_one_in_commands_frames_params_and_speeds(capsys, tmp_path):
    items = (
        MissionItem(command=MavCmd.NAV_TAKEOFF, frame=MavFrame.GLOBAL_RELATIVE_ALT, param4=math.nan,
                    lat_deg=47.3977, lon_deg=8.5456, alt_m=5.0),
        MissionItem(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1, param2=2.5, param3=-1,
                    alt_m=math.nan),
        waypoint(47.3980, 8.5456, 5.0, acceptance_radius_m=3.0),
        MissionItem(command=MavCmd.NAV_LAND, frame=MavFrame.GLOBAL, lat_deg=47.3977, lon_deg=8.5456, alt_m=488.0),
    )
    sent, got = _round_trip(capsys, tmp_path, Mission(items=items, meta=PlanMeta(cruise_speed_mps=2.5,
                                                                                  hover_speed_mps=2.5)),
                            params={"MPC_XY_CRUISE": 7.0})
    assert [(i.command, i.frame) for i in got.items] == [(i.command, i.frame) for i in sent.items]
    for a, b in zip(sent.items, got.items):
        assert b.params == pytest.approx(a.params, abs=1e-6, nan_ok=True)
    assert (got.meta.cruise_speed_mps, got.meta.hover_speed_mps) == (2.5, 2.5)  # the DO_CHANGE_SPEED, not 15/5


def test_without_a_speed_item_the_plan_speed_is_the_vehicle_cruise_speed(capsys, tmp_path):
    items = (waypoint(47.3977, 8.5456, 5.0), waypoint(47.3980, 8.5456, 5.0))
    _, got = _round_trip(capsys, tmp_path, Mission(items=items), params={"MPC_XY_CRUISE": 4.5})
    assert (got.meta.cruise_speed_mps, got.meta.hover_speed_mps) == (4.5, 4.5)


def test_download_asks_for_home_when_the_vehicle_does_not_stream_it(capsys, tmp_path, plan):
    server = MissionServer()
    with FakeVehicle(mission_server=server, stream_home=False) as vehicle:
        assert run(capsys, "mission", "upload", str(plan[0]), "--connect", vehicle.url)[0] == 0
        target = tmp_path / "back.plan"
        code, _, err = run(capsys, "mission", "download", str(target), "--connect", vehicle.url)
        asked = [m.param1 for m in vehicle.commands_seen if m.command == 512]
    assert code == 0, err
    assert asked == [242.0]
    assert load_mission(target).planned_home.lat_deg == pytest.approx(47.3977419)


def test_clear_empties_the_vehicle_list(capsys, plan):
    server = MissionServer()
    with FakeVehicle(mission_server=server) as vehicle:
        assert run(capsys, "mission", "upload", str(plan[0]), "--connect", vehicle.url)[0] == 0
        code, out, _ = run(capsys, "mission", "clear", "--connect", vehicle.url)
    assert code == 0 and server.lists[0] == ()


def test_start_switches_to_mission_mode(capsys):
    with FakeVehicle() as vehicle:
        code, out, _ = run(capsys, "mission", "start", "--connect", vehicle.url)
        mode = vehicle.custom_mode
    assert code == 0 and out.strip() == "mission start: ACCEPTED"
    assert mode == 4 << 16 | 4 << 24


def test_invalid_file_fails_before_connecting(capsys, tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    code, out, err = run(capsys, "mission", "upload", str(bad), "--connect", "udpout:127.0.0.1:9")
    assert code == 1 and str(bad) in err and "waiting for vehicle" not in err


def test_vehicle_rejection_is_reported_and_exit_nonzero(capsys, plan):
    server = MissionServer(capacity=5)
    with FakeVehicle(mission_server=server) as vehicle:
        code, out, _ = run(capsys, "mission", "upload", str(plan[0]), "--connect", vehicle.url)
    assert code == 1 and "NO_SPACE" in out


def test_500_item_upload_through_the_link_takes_under_a_second():
    from groundnav.bench.link import measure_link_mission_upload

    assert measure_link_mission_upload()["link_mission_upload_500_s"] < 1.0


QGC_FENCE_PLAN = Mission(
    items=(waypoint(47.3977, 8.5456, 10.0), waypoint(47.3980, 8.5460, 10.0)),
    fence=GeoFence(
        polygons=(FencePolygon(True, ((47.399, 8.544), (47.399, 8.548), (47.396, 8.548), (47.396, 8.544))),),
        circles=(FenceCircle(False, 47.3979, 8.5462, 25.5),),
    ),
    rally=RallyPoints((RallyPoint(47.3975, 8.545, 30.0), RallyPoint(47.3982, 8.5449, 12.5))),
)


def assert_same_fence_and_rally(sent, got):
    """Field by field; positions to the wire's 1e-7 degree."""
    assert len(got.fence.polygons) == len(sent.fence.polygons) and len(got.fence.circles) == len(sent.fence.circles)
    for a, b in zip(sent.fence.polygons, got.fence.polygons):
        assert (a.inclusion, a.version) == (b.inclusion, b.version)
        assert [c for v in b.vertices for c in v] == pytest.approx([c for v in a.vertices for c in v], abs=1e-7)
    for a, b in zip(sent.fence.circles, got.fence.circles):
        assert (a.inclusion, a.radius_m, a.version) == (b.inclusion, b.radius_m, b.version)
        assert (b.lat_deg, b.lon_deg) == pytest.approx((a.lat_deg, a.lon_deg), abs=1e-7)
    assert len(got.rally.points) == len(sent.rally.points)
    for a, b in zip(sent.rally.points, got.rally.points):
        assert (b.lat_deg, b.lon_deg, b.alt_m) == pytest.approx((a.lat_deg, a.lon_deg, a.alt_m), abs=1e-7)


def test_a_plan_uploads_mission_fence_and_rally_and_says_what_each_got(capsys, tmp_path):
    path = tmp_path / "fenced.plan"
    save_mission(QGC_FENCE_PLAN, path)
    server = MissionServer()
    with FakeVehicle(mission_server=server) as fake:
        code, out, err = run(capsys, "mission", "upload", str(path), "--connect", fake.url)
        assert code == 0, err
        lines = out.splitlines()
        assert [line.split(":")[0] for line in lines] == ["mission", "fence", "rally"]
        assert all("accepted" in line for line in lines)
        assert [len(server.lists[k]) for k in (0, 1, 2)] == [2, 5, 2]
        assert [i.command for i in server.lists[1]] == [5001] * 4 + [5004]
        back = tmp_path / "back.plan"
        code, out, err = run(capsys, "mission", "download", str(back), "--connect", fake.url)
    assert code == 0, err
    assert "2 mission items, 5 fence items, 2 rally items" in out
    assert_same_fence_and_rally(QGC_FENCE_PLAN, load_mission(back))


def test_a_plan_without_fence_clears_the_vehicles_fence_and_a_refused_mission_sends_no_fence(capsys, tmp_path):
    server = MissionServer()
    with FakeVehicle(mission_server=server) as fake:
        path = tmp_path / "fenced.plan"
        save_mission(QGC_FENCE_PLAN, path)
        assert run(capsys, "mission", "upload", str(path), "--connect", fake.url)[0] == 0
        bare = tmp_path / "bare.plan"
        save_mission(Mission(items=QGC_FENCE_PLAN.items), bare)
        assert run(capsys, "mission", "upload", str(bare), "--connect", fake.url)[0] == 0
        assert server.lists[1] == () and server.lists[2] == ()
        save_mission(QGC_FENCE_PLAN, path)
        server.capacity = 1  # the mission (2 items) is refused
        code, out, _ = run(capsys, "mission", "upload", str(path), "--connect", fake.url)
    assert code == 1 and "not sent (the vehicle keeps its own): fence, rally" in out
    assert server.lists[1] == ()
