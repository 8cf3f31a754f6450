"""MAVProxy's `fence load` / `fence list` / `rally load` / `rally list` flows at pymavlink level (issue 17).

MAVProxy (not installed here) loads fence and rally files with pymavlink's
`mavwp.MissionItemProtocol_Fence` / `_Rally` and moves them with the mission
protocol and a mission_type; these tests replay its messages against the real
Runner with the scripted vehicle over loopback UDP.
"""

from __future__ import annotations

import io
import threading
import time

import pytest
from pymavlink import mavutil, mavwp

from tests.mavlink.scripted_vehicle import ScriptedVehicle, ned_to_geodetic
from tests.mavlink.test_mavsdk_client import _free_udp_port
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url

pytestmark = pytest.mark.skipif(not hasattr(mavwp, "MissionItemProtocol_Fence"), reason="pymavlink too old")


@pytest.fixture
def mav(monkeypatch):
    monkeypatch.setenv("MAVLINK20", "1")
    port = _free_udp_port()
    vehicle = ScriptedVehicle()
    link = Link(parse_url(f"udpout:127.0.0.1:{port}"))
    runner = Runner(vehicle, [link], [LinkKind.GCS], 1.0, io.StringIO())
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    assert conn.wait_heartbeat(timeout=10) is not None
    yield vehicle, conn
    stop.set()
    thread.join(timeout=5)
    conn.close()
    link.close()


def _recv(conn, types, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=types, blocking=True, timeout=0.2)
        if msg is not None:
            return msg
    raise AssertionError(f"no {types}")


def _load(conn, loader):
    """MAVProxy's `fence load` / `rally load` after reading the file: COUNT, answer requests, ACK."""
    kind = loader.mav_mission_type()
    conn.mav.mission_count_send(1, 1, loader.count(), kind)
    while True:
        msg = _recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
        if msg.get_type() == "MISSION_ACK":
            assert msg.mission_type == kind
            return msg.type
        assert msg.mission_type == kind
        w = loader.item(msg.seq)
        conn.mav.mission_item_int_send(1, 1, w.seq, w.frame, w.command, w.current, w.autocontinue,
                                       w.param1, w.param2, w.param3, w.param4,
                                       int(w.x * 1e7), int(w.y * 1e7), w.z, kind)  # fmt: skip


def _list(conn, loader):
    """MAVProxy's `fence list` / `rally list`: REQUEST_LIST, request each item, ACK; fills ``loader``."""
    kind = loader.mav_mission_type()
    conn.mav.mission_request_list_send(1, 1, kind)
    count = _recv(conn, ["MISSION_COUNT"])
    assert count.mission_type == kind
    loader.clear()
    for seq in range(count.count):
        conn.mav.mission_request_int_send(1, 1, seq, kind)
        item = _recv(conn, ["MISSION_ITEM_INT"])
        assert (item.seq, item.mission_type) == (seq, kind)
        item.x, item.y = item.x * 1e-7, item.y * 1e-7  # MAVProxy keeps degrees in its loader
        loader.add(item)
    conn.mav.mission_ack_send(1, 1, 0, kind)
    return count.count


def _wpl(rows) -> str:
    lines = ["QGC WPL 110"]
    for seq, (frame, cmd, p1, n, e, z) in enumerate(rows):
        lat, lon, _ = ned_to_geodetic(n, e, 0.0)
        lines.append(f"{seq}\t0\t{frame}\t{cmd}\t{p1:f}\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{z:f}\t1")
    return "\n".join(lines) + "\n"


def test_fence_load_then_list_gives_the_file_back(mav, tmp_path):
    vehicle, conn = mav
    rows = [(0, 5000, 0, 0, 0, 0)] + [(0, 5001, 4, n, e, 0) for n, e in ((-40, -40), (-40, 40), (40, 40), (40, -40))]
    rows.append((0, 5004, 10.0, 10, 10, 0))
    path = tmp_path / "fence.txt"
    path.write_text(_wpl(rows))
    loader = mavwp.MissionItemProtocol_Fence(1, 1)
    loader.load(str(path))
    assert _load(conn, loader) == mavutil.mavlink.MAV_MISSION_ACCEPTED
    assert [i.command for i in vehicle.plan_items(1)] == [5000, 5001, 5001, 5001, 5001, 5004]
    listed = mavwp.MissionItemProtocol_Fence(1, 1)
    assert _list(conn, listed) == 6
    saved = tmp_path / "saved.txt"
    listed.save(str(saved))
    assert saved.read_text() == _saved(loader, tmp_path)


def test_rally_load_then_list_gives_the_file_back(mav, tmp_path):
    vehicle, conn = mav
    path = tmp_path / "rally.txt"
    path.write_text(_wpl([(3, 5100, 0, 30, 0, 15.0), (3, 5100, 0, -20, 10, 25.0)]))
    loader = mavwp.MissionItemProtocol_Rally(1, 1)
    loader.load(str(path))
    assert _load(conn, loader) == mavutil.mavlink.MAV_MISSION_ACCEPTED
    listed = mavwp.MissionItemProtocol_Rally(1, 1)
    assert _list(conn, listed) == 2
    assert _saved(listed, tmp_path) == _saved(loader, tmp_path)


def test_a_fence_load_with_a_broken_polygon_is_refused_and_the_old_fence_stays(mav, tmp_path):
    vehicle, conn = mav
    path = tmp_path / "good.txt"
    path.write_text(_wpl([(0, 5003, 50.0, 0, 0, 0)]))
    good = mavwp.MissionItemProtocol_Fence(1, 1)
    good.load(str(path))
    assert _load(conn, good) == mavutil.mavlink.MAV_MISSION_ACCEPTED
    path.write_text(_wpl([(0, 5001, 3, 0, 0, 0), (0, 5001, 3, 0, 10, 0)]))  # says 3 vertices, has 2
    bad = mavwp.MissionItemProtocol_Fence(1, 1)
    bad.load(str(path))
    assert _load(conn, bad) == mavutil.mavlink.MAV_MISSION_INVALID_PARAM1
    assert [i.command for i in vehicle.plan_items(1)] == [5003]


def _saved(loader, tmp_path) -> str:
    out = tmp_path / "x.txt"
    loader.save(str(out))
    return out.read_text()
