"""The link over loopback UDP against a scripted vehicle: heartbeat, loss/regain, corrupt input."""

import socket
import threading
import time

import pytest

from groundnav.config import LinkConfig
from groundnav.link import messages as mav
from groundnav.link.mavlink_io import LinkError, open_link
from groundnav.link.monitor import LinkEventKind

from .link_fake_vehicle import FakeVehicle


def wait_until(predicate, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


def test_gcs_heartbeat_is_255_gcs_at_1_hz():
    with FakeVehicle(telemetry=False) as vehicle, open_link(LinkConfig(url=vehicle.url)) as link:
        assert link.wait_vehicle(3.0) == 1
        time.sleep(2.2)
        beats = [m for m in vehicle.received if m.get_type() == "HEARTBEAT"]
    assert 2 <= len(beats) <= 4
    assert all(m.get_srcSystem() == 255 and m.type == 6 and m.autopilot == 8 for m in beats)
    assert all(m.get_msgbuf()[0] == 0xFD for m in beats)  # MAVLink 2, no MAVLINK20 variable needed


def test_mavlink1_output_by_configuration():
    with FakeVehicle(telemetry=False) as vehicle, open_link(LinkConfig(url=vehicle.url, mavlink2=False)) as link:
        assert link.wait_vehicle(3.0) == 1
        beats = [m for m in vehicle.received if m.get_type() == "HEARTBEAT"]
    assert beats and all(m.get_msgbuf()[0] == 0xFE for m in beats)


def test_link_lost_within_timeout_and_regained():
    events = []
    got = threading.Event()
    config = LinkConfig(heartbeat_timeout_s=0.5)
    with FakeVehicle(telemetry=False, heartbeat_hz=20.0) as vehicle:
        with open_link(LinkConfig(**{**config.__dict__, "url": vehicle.url})) as link:
            link.subscribe_events(lambda e: (events.append((e, time.monotonic())), got.set()))
            assert link.wait_vehicle(3.0) == 1
            vehicle.heartbeats_enabled.clear()
            t_stop = time.monotonic()
            assert wait_until(lambda: any(e.kind is LinkEventKind.LOST for e, _ in events))
            t_lost = next(t for e, t in events if e.kind is LinkEventKind.LOST)
            assert 0.4 <= t_lost - t_stop <= 0.5 + 0.3
            assert not link.stats(1).connected
            vehicle.heartbeats_enabled.set()
            assert wait_until(lambda: any(e.kind is LinkEventKind.REGAINED for e, _ in events))
            assert link.stats(1).connected and link.stats(1).lost_count == 1
    assert [e.kind for e, _ in events] == [LinkEventKind.FOUND, LinkEventKind.LOST, LinkEventKind.REGAINED]


def test_corrupt_frames_are_dropped_and_counted_while_good_ones_arrive():
    with FakeVehicle(telemetry=False) as vehicle, open_link(LinkConfig(url=vehicle.url)) as link:
        received = []
        link.subscribe(lambda msg, now: received.append(msg.get_type()))
        assert link.wait_vehicle(3.0) == 1
        frame = bytearray(mav.Encoder(1, 1).encode(mav.make("STATUSTEXT", severity=6, text="ok")))
        corrupt = bytearray(frame)
        corrupt[-2] ^= 0x5A
        for _ in range(5):
            vehicle.send_raw(bytes(corrupt))
            vehicle.send_raw(b"\xfd\xff\x00garbage")
        vehicle.send_raw(bytes(frame))
        assert wait_until(lambda: "STATUSTEXT" in received)
        assert link.bad_frames >= 5
        assert link.stats(1).connected


def test_subscriber_exception_does_not_stop_the_receive_loop():
    with FakeVehicle(telemetry=True) as vehicle, open_link(LinkConfig(url=vehicle.url)) as link:
        def bad(msg, now):
            raise RuntimeError("boom")

        types = []
        link.subscribe(bad)
        link.subscribe(lambda msg, now: types.append(msg.get_type()))
        assert link.wait_vehicle(3.0) == 1
        assert wait_until(lambda: types.count("HEARTBEAT") >= 3)
        assert link.callback_errors > 0


def test_message_rates_and_loss_are_measured():
    with FakeVehicle(telemetry=True, heartbeat_hz=20.0) as vehicle, open_link(
        LinkConfig(url=vehicle.url, rate_window_s=0.5)
    ) as link:
        assert link.wait_vehicle(3.0) == 1
        time.sleep(1.3)
        stats = link.stats(1)
    assert 10.0 <= stats.rates_hz["HEARTBEAT"] <= 30.0
    assert stats.loss_pct == 0.0 and stats.messages_received > 50


def test_udpin_answers_the_vehicle_that_talks_first():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    vehicle.settimeout(0.2)
    enc = mav.Encoder(3, 1)
    heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3,
                         mavlink_version=3)
    with open_link(LinkConfig(url=f"udpin:127.0.0.1:{port}", heartbeat_period_s=0.1)) as link:
        vehicle.sendto(enc.encode(heartbeat), ("127.0.0.1", port))
        assert link.wait_vehicle(2.0) == 3
        data, _ = vehicle.recvfrom(65535)
    vehicle.close()
    assert mav.Parser().feed(data)[0].get_srcSystem() == 255


def test_tcp_client_link():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    with open_link(LinkConfig(url=f"tcp:127.0.0.1:{port}")) as link:
        conn, _ = server.accept()
        conn.sendall(mav.Encoder(4, 1).encode(mav.make(
            "HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3, mavlink_version=3)))
        assert link.wait_vehicle(2.0) == 4
        conn.settimeout(2.0)
        assert mav.Parser().feed(conn.recv(4096))[0].type == 6
        conn.close()
    server.close()


@pytest.mark.parametrize("url", ["udpin:nonsense", "udpout:127.0.0.1:notaport", "tcp:127.0.0.1:1"])
def test_bad_or_unreachable_url_raises_link_error(url):
    with pytest.raises(LinkError, match="127.0.0.1|nonsense|URL"):
        open_link(LinkConfig(url=url))


def test_udpin_port_already_listened_on_is_refused():
    with open_link(LinkConfig(url="udpin:127.0.0.1:0")) as first:
        port = first.local_address[1]
        assert port > 0
        with pytest.raises(LinkError, match=f"UDP port {port} is already in use"):
            open_link(LinkConfig(url=f"udpin:127.0.0.1:{port}"))


def test_only_mavlink_io_imports_mavutil():
    import ast
    from pathlib import Path

    import groundnav

    root = Path(groundnav.__file__).parent
    importers = set()
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "pymavlink" and any(
                a.name == "mavutil" for a in node.names
            ):
                importers.add(path.relative_to(root).as_posix())
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                if any(n.startswith("pymavlink.mavutil") for n in names):
                    importers.add(path.relative_to(root).as_posix())
    assert importers == {"link/mavlink_io.py"}


def test_a_udpin_port_is_not_shareable_after_we_bind_it():
    with open_link(LinkConfig(url="udpin:127.0.0.1:0")) as link:
        thief = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        thief.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as mavutil and many tools do
        try:
            with pytest.raises(OSError):
                thief.bind(("127.0.0.1", link.local_address[1]))
        finally:
            thief.close()


def test_udpout_to_a_loopback_target_binds_localhost_only():
    target = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target.bind(("127.0.0.1", 0))
    try:
        with open_link(LinkConfig(url=f"udpout:127.0.0.1:{target.getsockname()[1]}")) as link:
            assert link.local_address[0] == "127.0.0.1"  # was 0.0.0.0 after the first send
    finally:
        target.close()


def test_an_empty_host_listens_on_localhost_and_a_tcpin_port_in_use_is_refused():
    with open_link(LinkConfig(url="udpin::0")) as link:
        assert link.local_address[0] == "127.0.0.1"
    holder = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    holder.bind(("127.0.0.1", 0))
    holder.listen(1)
    try:
        with pytest.raises(LinkError, match=f"TCP port {holder.getsockname()[1]} is already in use"):
            open_link(LinkConfig(url=f"tcpin:127.0.0.1:{holder.getsockname()[1]}"))
    finally:
        holder.close()


def test_udpin_answers_only_senders_of_valid_mavlink_at_most_max_peers():
    from groundnav.link.mavlink_io import MAX_PEERS

    heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=1, custom_mode=0, system_status=3,
                         mavlink_version=3)
    strangers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(200)]
    talkers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(MAX_PEERS + 4)]
    try:
        with open_link(LinkConfig(url="udpin:127.0.0.1:0")) as link:
            address = link.local_address
            for s in strangers:
                s.sendto(b"\x00", address)
            time.sleep(0.3)
            assert link.peers == ()  # mavutil answered every one of them, forever
            for i, s in enumerate(talkers):
                s.sendto(mav.Encoder(10 + i, 1).encode(heartbeat), address)
                time.sleep(0.01)
            time.sleep(0.3)
            assert len(link.peers) == MAX_PEERS and ("127.0.0.1", talkers[-1].getsockname()[1]) in link.peers
    finally:
        for s in strangers + talkers:
            s.close()
