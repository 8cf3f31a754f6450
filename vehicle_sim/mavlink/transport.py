"""Sockets for the endpoint, opened from pymavlink-style URL strings.

``udpout:HOST:PORT`` pushes to HOST:PORT (as PX4 SITL pushes to 14550/14540)
from an ephemeral port bound to the one local address that routes to HOST
(127.0.0.1 for a loopback target, so nobody else on the network can talk to
it); ``udpin:HOST:PORT`` listens; ``tcpin:HOST:PORT`` accepts up to
:data:`MAX_TCP_CLIENTS` TCP clients; ``tcp:HOST:PORT`` connects as one (the
companion computer to an autopilot's TCP port). A host left empty means 127.0.0.1: only
an address the user names exposes the vehicle. Listening UDP ports are bound
without SO_REUSEADDR, so a second program on the same port is an error, not a
silent share of the vehicle's traffic. ``serial:DEVICE:BAUD`` (or
pymavlink's ``DEVICE,BAUD``) is a telemetry radio or USB link, opened with
pyserial non-blocking: one byte stream, its one peer whoever is at the far end.

Every link also answers its *peers*: an address becomes one when the caller
says it sent valid MAVLink (:meth:`Link.add_peer`), never for mere bytes, and
stays one until silent for :data:`PEER_TIMEOUT_S`. The table holds at most
:data:`MAX_PEERS` (the least recently heard goes first), so no number of
source ports can multiply what each frame costs to send. All sockets are
non-blocking; socket errors (a peer's port closed, a client gone) never
propagate.
"""

from __future__ import annotations

import errno
import itertools
import os
import socket
import time
from dataclasses import dataclass
from typing import Any

PEER_TIMEOUT_S = 10.0
#: Peers one UDP link sends to besides its fixed target (PX4 serves a handful per instance).
MAX_PEERS = 16
#: TCP clients one tcpin link serves at once; further connections are closed at once.
MAX_TCP_CLIENTS = 8
#: How long ``tcp:HOST:PORT`` waits for the connection, s.
CONNECT_TIMEOUT_S = 5.0
_MAX_DATAGRAM = 65535
_LOCALHOST = "127.0.0.1"
#: Serial: the baud when none is given (SiK radios' default), the range accepted, and
#: how much not-yet-written output one link holds before it drops frames (a radio
#: slower than the telemetry it is given must shed load, never block the vehicle).
DEFAULT_BAUD = 57600
_BAUD_RANGE = (1200, 4_000_000)
SERIAL_TX_QUEUE_BYTES = 8192
#: The stream id of a serial link's one byte stream.
SERIAL_STREAM = 0


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed link URL.

    Attributes:
        scheme: ``udpout``, ``udpin``, ``tcpin``, ``tcp`` or ``serial``.
        host: address to send to (udpout, tcp) or bind (udpin, tcpin); the device for serial.
        port: UDP/TCP port; the baud rate for serial.
    """

    scheme: str
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.scheme}:{self.host}:{self.port}"


_EXPECTED = (
    "expected udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD]"
    " (or DEVICE[,BAUD])"
)


def parse_url(url: str) -> LinkUrl:
    """Parse ``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``tcpin:HOST:PORT`` or ``tcp:HOST:PORT``
    (empty HOST: 127.0.0.1), ``serial:DEVICE[:BAUD]`` or pymavlink's ``DEVICE[,BAUD]`` (a path;
    BAUD default 57600).

    Raises:
        ValueError: naming the URL and what is wrong with it.
    """
    if url.startswith(("serial:", "/")):
        return _parse_serial(url)
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "tcpin", "tcp"):
        raise ValueError(f"link URL {url!r}: {_EXPECTED}")
    scheme, host, port_text = parts
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"link URL {url!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535 or (scheme in ("udpout", "tcp") and port == 0):
        raise ValueError(f"link URL {url!r}: port {port} out of range")
    return LinkUrl(scheme, host or _LOCALHOST, port)


def _parse_serial(url: str) -> LinkUrl:
    if url.startswith("serial:"):
        device, sep, baud_text = url[len("serial:") :].rpartition(":")
        if not sep:
            device, baud_text = baud_text, ""
    else:
        device, _, baud_text = url.partition(",")
    if not device:
        raise ValueError(f"link URL {url!r}: no serial device; {_EXPECTED}")
    return LinkUrl("serial", device, parse_baud(baud_text, f"link URL {url!r}") if baud_text else DEFAULT_BAUD)


def parse_baud(text: str, where: str) -> int:
    """A serial baud rate from text, or ValueError naming ``where`` and the accepted range."""
    low, high = _BAUD_RANGE
    if not text.isdigit() or not low <= int(text) <= high:
        raise ValueError(f"{where}: baud {text!r} is not a whole number in {low}..{high} (radios: 57600, 115200)")
    return int(text)


@dataclass(frozen=True, slots=True)
class Received:
    """One chunk read from a link.

    Attributes:
        data: a UDP datagram or a piece of a TCP stream.
        stream: None for UDP, else the id of the TCP client it came from.
        addr: the UDP sender (a peer candidate), None for TCP.
    """

    data: bytes
    stream: int | None
    addr: tuple[str, int] | None


def _bind(sock: socket.socket, url: LinkUrl, address: tuple[str, int]) -> None:
    """Bind, turning "in use" into an error that says what to do."""
    try:
        sock.bind(address)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise OSError(
                f"link {url}: port {address[1]} is already in use on {address[0]} "
                "(another vehicle-sim or ground station?); choose another port"
            ) from None
        raise OSError(f"link {url}: cannot bind {address[0]}:{address[1]}: {exc.strerror}") from None


def _source_address(host: str, port: int) -> str:
    """The local address the kernel would send to ``host`` from (127.0.0.1 for a loopback host)."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect((host, port))  # UDP connect: a route lookup, nothing is sent
        return probe.getsockname()[0]
    finally:
        probe.close()


class Link:
    """One MAVLink link: its sockets, its peers, and send/receive of raw bytes."""

    def __init__(self, url: LinkUrl) -> None:
        """Open the link's sockets.

        Raises:
            OSError: the address cannot be bound (the message names the port and
                says when it is in use), or the udpout host cannot be resolved.
        """
        self.url = url
        self._peers: dict[tuple[str, int], float] = {}
        self._fixed: tuple[str, int] | None = None
        self._clients: dict[socket.socket, int] = {}
        self._stream_ids = itertools.count(1)
        self._closed_streams: list[int] = []
        self._listener: socket.socket | None = None
        self._udp: socket.socket | None = None
        self._serial: Any = None
        self._tx = bytearray()
        self.tx_dropped = 0
        """Frames a serial link dropped because the device could not take them."""
        self._next_expiry_s = 0.0
        if url.scheme == "serial":
            self._serial = _open_serial(url)
            return
        if url.scheme == "tcp":
            self._connect(url)
            return
        if url.scheme == "tcpin":
            self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            # TCP only: lets a restart bind while old connections sit in TIME_WAIT; on
            # Linux it never lets a second listener share the port.
            self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            _bind(self._listener, url, (url.host, url.port))
            self._listener.listen(MAX_TCP_CLIENTS)
            self._listener.setblocking(False)
            return
        self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._udp.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self._udp.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)  # room for a burst
        if url.scheme == "udpin":
            _bind(self._udp, url, (url.host, url.port))
        else:
            try:
                target = (socket.gethostbyname(url.host), url.port)
                source = _source_address(*target)
            except OSError as exc:
                self._udp.close()
                raise OSError(f"link {url}: cannot reach {url.host}: {exc.strerror or exc}") from None
            _bind(self._udp, url, (source, 0))
            self._fixed = target
        self._udp.setblocking(False)

    def _connect(self, url: LinkUrl) -> None:
        """``tcp:HOST:PORT``: one client connection (a companion to an autopilot's TCP port)."""
        try:
            client = socket.create_connection((url.host, url.port), timeout=CONNECT_TIMEOUT_S)
        except OSError as exc:
            raise OSError(f"link {url}: cannot connect: {exc.strerror or exc}") from None
        client.setblocking(False)
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._clients[client] = next(self._stream_ids)

    @property
    def local_port(self) -> int:
        """The port we receive on (ephemeral for udpout; the baud for serial)."""
        return self.local_address[1]

    @property
    def local_address(self) -> tuple[str, int]:
        """The (address, port) we receive on; (device, baud) for a serial link."""
        if self._serial is not None:
            return self.url.host, self.url.port
        sock = self._listener or self._udp or next(iter(self._clients), None)
        assert sock is not None
        return sock.getsockname()[:2]

    def describe(self) -> str:
        """The URL and where it receives, for the start-up line."""
        if self._serial is not None:
            return str(self.url)
        return f"{self.url} (local port {self.local_port})"

    @property
    def trusted(self) -> bool:
        """Only this machine can reach the link: bound to a loopback address, or a serial
        device (a cable or radio the user plugged in, as a localhost socket is theirs)."""
        return self._serial is not None or self.local_address[0].startswith("127.")

    @property
    def peers(self) -> tuple[tuple[str, int], ...]:
        """UDP peers currently answered (besides the udpout target)."""
        return tuple(self._peers)

    def sockets(self) -> list[Any]:
        """Sockets (or the serial port: anything with ``fileno``) to wait on for reading."""
        socks = [s for s in (self._listener, self._udp, self._serial) if s is not None]
        return socks + list(self._clients)

    def read(self, sock: socket.socket) -> list[Received]:
        """Drain one readable socket (one of :meth:`sockets`).

        A TCP client that closed is dropped; its stream id comes out of
        :meth:`drain_closed_streams` so the caller can free its parser.
        """
        out: list[Received] = []
        if sock is self._listener:
            self._accept()
            return out
        if sock is self._serial:
            return self._read_serial()
        if sock is self._udp:
            while True:
                try:
                    data, addr = sock.recvfrom(_MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP port unreachable from a vanished peer
                    continue
                out.append(Received(data, None, addr[:2]))
            return out
        stream = self._clients.get(sock)
        if stream is None:
            return out
        try:
            data = sock.recv(_MAX_DATAGRAM)
        except (BlockingIOError, InterruptedError):
            return out
        except OSError:
            data = b""
        if data:
            out.append(Received(data, stream, None))
        else:
            self._drop_client(sock)
        return out

    def add_peer(self, addr: tuple[str, int], now_s: float) -> None:
        """Answer ``addr`` from now on: it sent valid MAVLink at ``now_s`` (wall clock, s)."""
        if addr == self._fixed:
            return
        self._peers.pop(addr, None)  # re-insert: the dict stays ordered by last heard
        self._peers[addr] = now_s
        if len(self._peers) > MAX_PEERS:
            del self._peers[next(iter(self._peers))]

    def drain_closed_streams(self) -> list[int]:
        """Stream ids of TCP clients gone since the last call."""
        closed, self._closed_streams = self._closed_streams, []
        return closed

    def _accept(self) -> None:
        assert self._listener is not None
        while True:
            try:
                client, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError, OSError):
                return
            if len(self._clients) >= MAX_TCP_CLIENTS:
                client.close()
                continue
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._clients[client] = next(self._stream_ids)

    def _drop_client(self, client: socket.socket) -> None:
        stream = self._clients.pop(client, None)
        if stream is not None:
            self._closed_streams.append(stream)
        client.close()

    def _expire(self, now_s: float) -> None:
        """Forget peers silent for :data:`PEER_TIMEOUT_S` (checked once a second)."""
        if now_s < self._next_expiry_s:
            return
        self._next_expiry_s = now_s + 1.0
        for addr in [a for a, t in self._peers.items() if now_s - t > PEER_TIMEOUT_S]:
            del self._peers[addr]

    def _read_serial(self) -> list[Received]:
        try:
            data = self._serial.read(max(1, self._serial.in_waiting))
        except Exception:  # device unplugged: nothing to read; the write side counts drops
            return []
        return [Received(bytes(data), SERIAL_STREAM, None)] if data else []

    def _send_serial(self, data: bytes) -> None:
        """Queue a whole frame (or drop it whole when the device is behind) and write what fits."""
        if len(self._tx) + len(data) > SERIAL_TX_QUEUE_BYTES:
            self.tx_dropped += 1
        else:
            self._tx += data
        try:
            # os.write, not Serial.write: pyserial 3.5 spins on EAGAIN even with write_timeout=0.
            written = os.write(self._serial.fileno(), self._tx)
        except OSError:  # full (EAGAIN) or a gone device: keep queueing, then dropping; never raise
            written = 0
        del self._tx[:written]

    def send(self, data: bytes, now_s: float | None = None) -> None:
        """Send one frame to every current peer (dropped silently on socket errors)."""
        if self._serial is not None:
            self._send_serial(data)
            return
        now_s = time.monotonic() if now_s is None else now_s
        if self._udp is not None:
            self._expire(now_s)
            targets = list(self._peers)
            if self._fixed is not None:
                targets.append(self._fixed)
            for addr in targets:
                try:
                    self._udp.sendto(data, addr)
                except OSError:
                    pass
            return
        for client in list(self._clients):
            try:
                client.send(data)
            except (BlockingIOError, InterruptedError):
                pass  # slow client: drop this frame rather than block the vehicle
            except OSError:
                self._drop_client(client)

    def send_to(self, data: bytes, peer: tuple[str, int] | int) -> None:
        """Send one frame to one peer: a UDP address, or the stream id of a TCP client.

        A reply meant for one ground station (a mission transfer's requests, an FTP
        reply) reaches it alone; a peer that is gone is skipped silently.
        """
        if self._serial is not None:
            self._send_serial(data)
            return
        if isinstance(peer, int):
            client = next((c for c, stream in self._clients.items() if stream == peer), None)
            if client is None:
                return
            try:
                client.send(data)
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                self._drop_client(client)
            return
        if self._udp is not None:
            try:
                self._udp.sendto(data, peer)
            except OSError:
                pass

    def close(self) -> None:
        """Close every socket (and the serial port)."""
        for sock in self.sockets():
            sock.close()
        self._clients.clear()


def _open_serial(url: LinkUrl) -> Any:
    """The device opened non-blocking (reads and writes return at once), or OSError saying why."""
    try:
        import serial  # pyserial; imported here so a UDP-only run never pays for it
    except ImportError:
        raise OSError(f"link {url}: serial links need pyserial (pip install pyserial)") from None
    if not os.path.exists(url.host):
        raise OSError(f"link {url}: no such device {url.host} (is the radio plugged in? see ls /dev/tty*)")
    try:
        return serial.Serial(url.host, url.port, timeout=0, write_timeout=0)
    except (serial.SerialException, ValueError, OSError) as exc:
        raise OSError(f"link {url}: cannot open {url.host}: {exc}") from None
