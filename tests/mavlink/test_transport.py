import socket
import time

import pytest

from vehicle_sim.mavlink.transport import Link, parse_url


def test_parse_url_accepts_pymavlink_forms_and_names_the_bad_ones():
    assert str(parse_url("udpout:127.0.0.1:14550")) == "udpout:127.0.0.1:14550"
    assert parse_url("tcpin:0.0.0.0:5760").port == 5760
    for bad in ("udp://127.0.0.1:14550", "serial:/dev/ttyUSB0", "udpout:host:port", "udpin:1.2.3.4:70000"):
        with pytest.raises(ValueError, match="link URL"):
            parse_url(bad)


def _read_all(link: Link, timeout_s: float = 1.0):
    out = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not out:
        for sock in link.sockets():
            out.extend(link.read(sock))
        time.sleep(0.01)
    return out


def test_udpout_pushes_to_its_target_and_also_answers_whoever_talks_to_it():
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
                chunks.extend(link.read(sock))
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
