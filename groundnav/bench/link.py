"""The full link path: a 500-item upload through `Station`, and datagrams into the telemetry store.

``link_mission_upload_500_s`` (the upload the CLI does, against a vehicle thread
streaming telemetry) and ``link_ingest_msgs_per_s`` / ``link_ingest_received_pct``
(loopback UDP into the link's receive thread, wall clock).
"""

from __future__ import annotations

import time

from bench_harness import Figures
from groundnav.bench.telemetry import INGEST_MESSAGES, stream_frames

_UPLOAD_ITEMS = 500


class _LoopbackVehicle:
    """A vehicle thread on 127.0.0.1:0: 50 Hz heartbeat + attitude, and the mission server."""

    def __init__(self) -> None:
        import socket
        import threading

        from groundnav.link import messages as mav
        from groundnav.protocol.mission_server import MissionServer

        self.server = MissionServer(capacity=_UPLOAD_ITEMS)
        self._mav = mav
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.005)
        self.url = f"udpout:127.0.0.1:{self._sock.getsockname()[1]}"
        self._encoder = mav.Encoder(1, 1)
        self._parser = mav.Parser()
        self._peer = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _send(self, msg) -> None:
        if self._peer is not None:
            self._sock.sendto(self._encoder.encode(msg), self._peer)

    def _run(self) -> None:
        mav = self._mav
        heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3,
                             mavlink_version=3)
        attitude = mav.make("ATTITUDE", time_boot_ms=0, roll=0.0, pitch=0.0, yaw=0.0, rollspeed=0.0,
                            pitchspeed=0.0, yawspeed=0.0)
        next_s = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_s:
                next_s = now + 0.02
                self._send(heartbeat)
                self._send(attitude)
            for out in self.server.on_tick(now):
                self._send(out)
            try:
                data, self._peer = self._sock.recvfrom(65535)
            except OSError:
                continue
            for msg in self._parser.feed(data):
                for out in self.server.on_message(msg, time.monotonic()):
                    self._send(out)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()


def measure_link_mission_upload() -> Figures:
    """A 500-item upload through `Station` (link thread, telemetry store, protocol driver)."""
    from groundnav.config import Config, with_overrides
    from groundnav.model.mission import waypoint
    from groundnav.protocol.mission import MissionUpload
    from groundnav.station import Station

    items = [waypoint(47.3977 + i * 1e-5, 8.5456, 10.0) for i in range(_UPLOAD_ITEMS)]
    vehicle = _LoopbackVehicle()
    try:
        config = with_overrides(Config(), link={"url": vehicle.url}, log={"enabled": False})
        with Station.open(config, log_name="bench") as station:
            if station.wait_vehicle(5.0) is None:
                raise RuntimeError("bench vehicle did not answer")
            t0 = time.perf_counter()
            result = station.run(MissionUpload(items, target_system=1, own_system=255), timeout_s=60.0)
            elapsed_s = time.perf_counter() - t0
    finally:
        vehicle.close()
    got = vehicle.server.lists[0]
    intact = result.ok and len(got) == len(items) and all(
        a.command == b.command and abs(a.lat_deg - b.lat_deg) < 1e-7 and abs(a.alt_m - b.alt_m) < 1e-6
        for a, b in zip(items, got)
    )
    return {"link_mission_upload_500_s": elapsed_s if intact else float("inf")}


def measure_link_ingest() -> Figures:
    """Wall-clock rate of the live link: 20,000 messages in 10-message UDP datagrams -> telemetry store."""
    import socket

    from groundnav.config import LinkConfig
    from groundnav.link import messages as mav
    from groundnav.link.mavlink_io import open_link
    from groundnav.model.telemetry import TelemetryStore

    frames = stream_frames(INGEST_MESSAGES)
    parser = mav.Parser()
    msgs = parser.feed(frames)
    encoder = mav.Encoder(1, 1)
    per_datagram = 10
    datagrams = [
        b"".join(encoder.encode(m) for m in msgs[i : i + per_datagram]) for i in range(0, len(msgs), per_datagram)
    ]
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.bind(("127.0.0.1", 0))
    vehicle.settimeout(5.0)
    link = open_link(LinkConfig(url=f"udpout:127.0.0.1:{vehicle.getsockname()[1]}"))
    try:
        store = TelemetryStore()
        link.subscribe(store.ingest)
        _, gcs = vehicle.recvfrom(65535)  # its first heartbeat gives us its address
        t0 = time.perf_counter()
        for i, datagram in enumerate(datagrams):
            vehicle.sendto(datagram, gcs)
            if i % 5 == 4:
                time.sleep(0.0002)  # pace below the socket buffer, as a radio would
        received, t_last = link.messages_received, time.perf_counter()
        while received < len(msgs) and time.perf_counter() - t_last < 0.5:  # until done or quiet
            if link.messages_received != received:
                received, t_last = link.messages_received, time.perf_counter()
            time.sleep(0.001)
        elapsed_s = t_last - t0
    finally:
        link.close()
        vehicle.close()
    return {
        "link_ingest_msgs_per_s": received / max(elapsed_s, 1e-9),
        "link_ingest_received_pct": 100.0 * received / len(msgs),
    }
