import socket
import time

import pytest

from tests.serial_pair import serial_pair
from vehicle_sim.mavlink.transport import (
    MAX_PEERS,
    MAX_TCP_CLIENTS,
    PEER_TIMEOUT_S,
    SERIAL_TX_QUEUE_BYTES,
    Link,
    LinkUrl,
    parse_url,
)


def test_parse_url_accepts_pymavlink_forms_and_names_the_bad_ones():
    assert str(parse_url("udpout:127.0.0.1:14550")) == "udpout:127.0.0.1:14550"
    assert parse_url("tcpin:0.0.0.0:5760").port == 5760
    for bad in ("udp://127.0.0.1:14550", "serial:/dev/ttyUSB0:fast", "udpout:host:port", "udpin:1.2.3.4:70000"):
        with pytest.raises(ValueError, match="link URL"):
            parse_url(bad)


def _read_all(link: Link, timeout_s: float = 1.0):
    out = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not out:
        for sock in link.sockets():
            out.extend((r.data, r.stream) for r in link.read(sock))
        time.sleep(0.01)
    return out


def test_udpout_pushes_to_its_target_and_also_answers_a_peer_once_it_sent_mavlink():
    target = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target.bind(("127.0.0.1", 0))
    target.settimeout(1.0)
    link = Link(parse_url(f"udpout:127.0.0.1:{target.getsockname()[1]}"))
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind(("127.0.0.1", 0))
    other.settimeout(1.0)
    try:
        link.send(b"hello")
        assert target.recv(100) == b"hello"
        other.sendto(b"hi", ("127.0.0.1", link.local_port))
        assert _read_all(link) == [(b"hi", None)]
        assert link.peers == ()  # bytes alone do not make a peer: the endpoint vouches for them
        link.add_peer(other.getsockname(), time.monotonic())
        link.send(b"both")
        assert target.recv(100) == b"both" and other.recv(100) == b"both"
    finally:
        link.close()
        target.close()
        other.close()


def test_udpout_to_a_closed_port_never_raises():
    link = Link(parse_url("udpout:127.0.0.1:9"))
    try:
        for _ in range(5):
            link.send(b"x")
        for sock in link.sockets():
            link.read(sock)
    finally:
        link.close()


def test_tcpin_keeps_each_client_a_separate_stream():
    link = Link(parse_url("tcpin:127.0.0.1:0"))
    a = socket.create_connection(("127.0.0.1", link.local_port))
    b = socket.create_connection(("127.0.0.1", link.local_port))
    try:
        _read_all(link, 0.3)  # accept both
        a.sendall(b"from-a")
        b.sendall(b"from-b")
        chunks = []
        deadline = time.monotonic() + 1.0
        while len(chunks) < 2 and time.monotonic() < deadline:
            for sock in link.sockets():
                chunks.extend((r.data, r.stream) for r in link.read(sock))
        assert {data for data, _ in chunks} == {b"from-a", b"from-b"}
        assert len({stream for _, stream in chunks}) == 2
        link.send(b"to-all")
        a.settimeout(1.0)
        b.settimeout(1.0)
        assert a.recv(100) == b"to-all" and b.recv(100) == b"to-all"
    finally:
        a.close()
        b.close()
        link.close()


def test_an_empty_host_and_a_loopback_udpout_target_bind_localhost_only():
    assert parse_url("udpin::14550").host == "127.0.0.1"
    link = Link(parse_url("udpout:127.0.0.1:9"))
    try:
        assert link.local_address[0] == "127.0.0.1"  # was 0.0.0.0: answered the external address too
    finally:
        link.close()


def test_a_second_listener_on_a_udpin_port_is_a_clear_error():
    first = Link(parse_url("udpin:127.0.0.1:0"))
    try:
        with pytest.raises(OSError, match=f"port {first.local_port} is already in use"):
            Link(parse_url(f"udpin:127.0.0.1:{first.local_port}"))
        thief = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        thief.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # what mavutil does
        try:
            with pytest.raises(OSError):
                thief.bind(("127.0.0.1", first.local_port))
        finally:
            thief.close()
    finally:
        first.close()


def test_a_tcpin_port_in_use_is_a_clear_error():
    first = Link(parse_url("tcpin:127.0.0.1:0"))
    try:
        with pytest.raises(OSError, match="already in use"):
            Link(parse_url(f"tcpin:127.0.0.1:{first.local_port}"))
    finally:
        first.close()


def test_the_peer_table_is_bounded_keeps_the_latest_and_expires():
    link = Link(parse_url("udpin:127.0.0.1:0"))
    try:
        for port in range(1000):
            link.add_peer(("127.0.0.1", 20000 + port), float(port) * 0.001)
        assert len(link.peers) == MAX_PEERS
        assert ("127.0.0.1", 20999) in link.peers and ("127.0.0.1", 20000) not in link.peers
        link.send(b"x", 1.0 + PEER_TIMEOUT_S + 0.5)
        assert link.peers == ()
    finally:
        link.close()


def test_tcpin_serves_a_bounded_number_of_clients_and_reports_the_closed_ones():
    link = Link(parse_url("tcpin:127.0.0.1:0"))
    clients = []
    try:
        for _ in range(MAX_TCP_CLIENTS + 3):
            clients.append(socket.create_connection(("127.0.0.1", link.local_port), timeout=2.0))
            _read_all(link, 0.05)  # accepts
        assert len(link.sockets()) == 1 + MAX_TCP_CLIENTS
        for c in clients:
            c.close()
        deadline = time.monotonic() + 2.0
        closed: list[int] = []
        while len(closed) < MAX_TCP_CLIENTS and time.monotonic() < deadline:
            for sock in link.sockets():
                link.read(sock)
            closed += link.drain_closed_streams()
        assert len(set(closed)) == MAX_TCP_CLIENTS and link.sockets() == link.sockets()[:1]
    finally:
        link.close()


def test_parse_url_accepts_serial_devices_in_both_spellings():
    assert parse_url("serial:/dev/ttyUSB0:115200") == LinkUrl("serial", "/dev/ttyUSB0", 115200)
    assert parse_url("/dev/ttyUSB0,57600") == LinkUrl("serial", "/dev/ttyUSB0", 57600)
    assert parse_url("/dev/ttyACM0") == LinkUrl("serial", "/dev/ttyACM0", 57600)
    for bad in ("/dev/ttyUSB0,0", "serial::57600", "/dev/ttyUSB0,57600x"):
        with pytest.raises(ValueError, match="link URL"):
            parse_url(bad)


def test_a_missing_serial_device_is_named():
    with pytest.raises(OSError, match="no such device /dev/ttyNOPE0"):
        Link(parse_url("serial:/dev/ttyNOPE0:57600"))


def _read_stream(link: Link, n_bytes: int, timeout_s: float = 2.0) -> tuple[bytes, set]:
    """A byte stream's first ``n_bytes`` (they may come in pieces) and the stream ids seen."""
    data, streams = b"", set()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and len(data) < n_bytes:
        for sock in link.sockets():
            for r in link.read(sock):
                data, streams = data + r.data, streams | {r.stream}
        time.sleep(0.01)
    return data, streams


def test_a_serial_link_carries_bytes_both_ways_and_is_trusted():
    with serial_pair() as (a, b):
        left, right = Link(parse_url(f"serial:{a}:115200")), Link(parse_url(f"{b},115200"))
        try:
            assert left.trusted and left.describe() == f"serial:{a}:115200"
            left.send(b"ping")
            right.send_to(b"pong", 0)  # a reply to the one stream there is
            assert _read_stream(right, 4) == (b"ping", {0})
            assert _read_stream(left, 4) == (b"pong", {0})
        finally:
            left.close()
            right.close()


def test_a_serial_link_nobody_reads_drops_whole_frames_instead_of_blocking():
    import os
    import pty
    import tty

    master, slave = pty.openpty()  # nobody reads the master: the device's buffer fills
    tty.setraw(slave)
    try:
        link = Link(parse_url(f"serial:{os.ttyname(slave)}:57600"))
        try:
            frame = bytes(range(200))
            t0 = time.monotonic()
            for _ in range(2000):  # 400 kB: far more than the pseudo-terminal and the queue hold
                link.send(frame)
            assert time.monotonic() - t0 < 2.0
            assert link.tx_dropped > 0
            assert len(link._tx) <= SERIAL_TX_QUEUE_BYTES and bytes(link._tx[-len(frame) :]) == frame
        finally:
            link.close()
    finally:
        os.close(master)
        os.close(slave)


def test_tcp_client_connects_to_a_tcpin_link_and_both_ways_work():
    server = Link(parse_url("tcpin:127.0.0.1:0"))
    client = Link(parse_url(f"tcp:127.0.0.1:{server.local_port}"))
    try:
        _read_all(server, 0.3)  # accept
        client.send(b"from-client")
        assert [d for d, _ in _read_all(server)] == [b"from-client"]
        server.send(b"from-server")
        assert [d for d, _ in _read_all(client)] == [b"from-server"]
    finally:
        client.close()
        server.close()


def test_tcp_client_to_a_closed_port_is_a_clear_error():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    with pytest.raises(OSError, match=f"tcp:127.0.0.1:{port}: cannot connect"):
        Link(parse_url(f"tcp:127.0.0.1:{port}"))
