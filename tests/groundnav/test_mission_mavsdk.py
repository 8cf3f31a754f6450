"""Against MAVSDK's vehicle-side MissionRawServer over loopback UDP: an upload arrives
exactly as sent, and (MAVSDK 4.1 serves it too) downloads and clears work."""

from __future__ import annotations

import math
import select
import threading
import time

import numpy as np
import pytest
from mavsdk.component_type import ComponentType
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.mission_raw_server import MissionRawServer
from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import MavCmd, MavFrame, MissionItem, waypoint
from groundnav.bench.mission import UdpPeer
from groundnav.protocol.mission import (
    MissionClear,
    MissionDownload,
    MissionUpload,
    drive,
    encode_item,
)

pytestmark = pytest.mark.timeout(60)

ITEMS = (
    MissionItem(command=MavCmd.NAV_TAKEOFF, param4=math.nan, lat_deg=47.3977508, lon_deg=8.5456073, alt_m=15.0, current=True),
    waypoint(47.3981713, 8.5459017, 15.0),
    MissionItem(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1, param2=8, param3=-1, alt_m=math.nan),
    waypoint(47.3983, 8.5465, 20.0, hold_s=2.0, yaw_deg=90.0),
    MissionItem(command=MavCmd.NAV_LOITER_TIME, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, param1=10, lat_deg=-35.3632622, lon_deg=149.1652379, alt_m=25.5),
    MissionItem(command=MavCmd.NAV_DELAY, frame=MavFrame.MISSION, param1=3, param2=-1, param3=-1, param4=-1, autocontinue=False),
    MissionItem(command=MavCmd.NAV_LAND, frame=MavFrame.GLOBAL, lat_deg=47.3977, lon_deg=8.5456, alt_m=488.25),
    MissionItem(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION),
) + tuple(waypoint(round(47.39 + i * 1e-5, 7), 8.54, 30.0 + i) for i in range(22))


class MavsdkVehicle:
    """MAVSDK as an autopilot with MissionRawServer, sending to our GCS socket."""

    def __init__(self, gcs_port: int) -> None:
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        self.sdk.add_any_connection(f"udpout://127.0.0.1:{gcs_port}")
        self.server = MissionRawServer(self.sdk.server_component())
        self.incoming: list = []
        self.cleared: list[int] = []
        self.event = threading.Event()
        self.server.subscribe_incoming_mission(self._on_mission)
        self.server.subscribe_clear_all(self._on_clear)

    def _on_mission(self, result, plan, _user_data=None):
        self.incoming.append((result, plan))
        self.event.set()

    def _on_clear(self, mission_type, _user_data=None):
        self.cleared.append(mission_type)
        self.event.set()

    def close(self) -> None:
        self.server.destroy()
        self.sdk.destroy()


class GcsLink:
    """Our side: a UDP socket speaking MAVLink 2 as system 255."""

    def __init__(self) -> None:
        self.peer = UdpPeer(255, 190)
        self._inbox: list = []

    def wait_for_vehicle(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while self.peer.remote is None and time.monotonic() < deadline:
            self.receive(0.1)
        assert self.peer.remote is not None, "no heartbeat from MAVSDK"
        self.peer.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))

    def send(self, msg) -> None:
        self.peer.send(msg)

    def receive(self, timeout_s: float):
        if not self._inbox:
            select.select([self.peer.sock], [], [], timeout_s)
            self._inbox.extend(self.peer.read())
        return self._inbox.pop(0) if self._inbox else None

    def run(self, transfer):
        return drive(transfer, self.send, self.receive, time.monotonic)


@pytest.fixture
def link():
    gcs = GcsLink()
    vehicle = MavsdkVehicle(gcs.peer.address[1])
    try:
        gcs.wait_for_vehicle(10.0)
        yield gcs, vehicle
    finally:
        vehicle.close()
        gcs.peer.close()


def _f32(value: float) -> float:
    return float(np.float32(value))


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_upload_arrives_exactly_as_sent(link):
    gcs, vehicle = link
    result = gcs.run(MissionUpload(ITEMS, target_system=1, target_component=1))
    assert result.ok, result
    assert vehicle.event.wait(5.0)
    (status, plan), = vehicle.incoming
    assert int(status) == 1  # MissionRawServerResult.SUCCESS
    received = plan.mission_items
    assert len(received) == len(ITEMS)
    for seq, (got, item) in enumerate(zip(received, ITEMS)):
        sent = encode_item(item, seq, 1, 1)
        assert (got.seq, got.frame, got.command, got.current, got.autocontinue, got.mission_type) == (
            seq, sent.frame, sent.command, sent.current, sent.autocontinue, 0
        )
        assert (got.x, got.y) == (sent.x, sent.y)
        for name in ("param1", "param2", "param3", "param4", "z"):
            assert _same(getattr(got, name), _f32(getattr(sent, name))), (seq, name)


def test_download_from_mavsdk_returns_the_uploaded_items(link):
    gcs, vehicle = link
    assert gcs.run(MissionUpload(ITEMS)).ok
    download = MissionDownload()
    result = gcs.run(download)
    assert result.ok, result
    assert len(download.items) == len(ITEMS)
    for got, item in zip(download.items, ITEMS):
        assert (got.command, got.frame, got.autocontinue) == (item.command, item.frame, item.autocontinue)
        assert got.lat_deg == pytest.approx(item.lat_deg, abs=1e-7, nan_ok=True)
        assert got.lon_deg == pytest.approx(item.lon_deg, abs=1e-7, nan_ok=True)
        for a, b in zip(got.params[:4] + (got.alt_m,), item.params[:4] + (item.alt_m,)):
            assert _same(a, _f32(b))


def test_clear_is_acknowledged_by_mavsdk(link):
    gcs, vehicle = link
    result = gcs.run(MissionClear())
    assert result.ok, result
    assert vehicle.event.wait(5.0) and vehicle.cleared == [0]
