"""Benchmark: upload a 500-item mission over loopback UDP (target < 1 s).

The ground station's `MissionUpload` and a `MissionServer` stand-in vehicle each own a
UDP socket on 127.0.0.1 and talk real MAVLink 2 frames; one thread serves both, so
the figure is the protocol's round trips plus encoding, decoding and socket cost.
"""

from __future__ import annotations

import select
import socket
import time
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import waypoint
from groundnav.protocol.mission import MissionUpload
from groundnav.protocol.mission_server import MissionServer

_BENCH_ITEMS = 500
_BENCH_DEADLINE_S = 30.0


class UdpPeer:
    """A MAVLink 2 endpoint on a loopback UDP socket, talking to one other address.

    Args:
        system: Our system id (header of what we send).
        component: Our component id.
    """

    def __init__(self, system: int, component: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.address: tuple[str, int] = self.sock.getsockname()
        self.remote: tuple[str, int] | None = None
        self._encoder = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self._decoder = mavlink.MAVLink(None)

    def send(self, msg: Any) -> None:
        """Send one message to `remote`."""
        if self.remote is not None:
            self.sock.sendto(msg.pack(self._encoder), self.remote)

    def read(self) -> list[Any]:
        """All messages waiting on the socket (no blocking); learns `remote` if unset."""
        out: list[Any] = []
        while True:
            try:
                data, sender = self.sock.recvfrom(65535)
            except BlockingIOError:
                return out
            if self.remote is None:
                self.remote = sender
            out.extend(self._decoder.parse_buffer(data) or [])

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


def upload_over_loopback(n_items: int) -> tuple[float, bool]:
    """Upload `n_items` waypoints to a stand-in vehicle over loopback UDP.

    Args:
        n_items: Mission length.

    Returns:
        (wall time from MISSION_COUNT to the vehicle's ACK in s, whether the vehicle
        holds exactly the uploaded items).
    """
    # Latitudes on the 1e-7 deg grid of MISSION_ITEM_INT, so the vehicle's copy compares equal.
    items = [waypoint(round(47.397 + i * 1e-5, 7), 8.545, 10.0 + i % 50) for i in range(n_items)]
    gcs, vehicle = UdpPeer(255, 190), UdpPeer(1, 1)
    gcs.remote, vehicle.remote = vehicle.address, gcs.address
    server = MissionServer(capacity=max(n_items, 1))
    upload = MissionUpload(items, target_system=1, target_component=1)
    try:
        t0 = time.perf_counter()
        for msg in upload.start(0.0):
            gcs.send(msg)
        while not upload.done:
            now_s = time.perf_counter() - t0
            if now_s > _BENCH_DEADLINE_S:
                break
            select.select([gcs.sock, vehicle.sock], [], [], 0.01)
            for msg in vehicle.read():
                for out in server.on_message(msg, now_s):
                    vehicle.send(out)
            for msg in gcs.read():
                for out in upload.on_message(msg, now_s):
                    gcs.send(out)
            for out in server.on_tick(now_s):
                vehicle.send(out)
            for out in upload.on_tick(now_s):
                gcs.send(out)
        elapsed_s = time.perf_counter() - t0
    finally:
        gcs.close()
        vehicle.close()
    result = upload.result
    intact = result is not None and result.ok and server.lists[0] == tuple(items)
    return elapsed_s, intact


def measure() -> dict[str, float]:
    """One repeat of the mission benchmark, for the `groundnav bench` runner.

    Returns:
        {"mission_upload_500_s": seconds}; infinity if the upload failed.
    """
    elapsed_s, intact = upload_over_loopback(_BENCH_ITEMS)
    return {"mission_upload_500_s": elapsed_s if intact else float("inf")}
