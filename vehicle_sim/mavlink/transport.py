"""Sockets for the endpoint, opened from pymavlink-style URL strings.

``udpout:HOST:PORT`` pushes to HOST:PORT from an ephemeral local port (as PX4
SITL pushes to 14550/14540); ``udpin:HOST:PORT`` listens; ``tcpin:HOST:PORT``
accepts any number of TCP clients. Every link also answers whoever talks to
it: a UDP peer that sends us MAVLink is sent everything the link sends until
it has been silent for :data:`PEER_TIMEOUT_S`. All sockets are non-blocking;
socket errors (a peer's port closed, a client gone) never propagate.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass

PEER_TIMEOUT_S = 10.0
_MAX_DATAGRAM = 65535


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed link URL.

    Attributes:
        scheme: ``udpout``, ``udpin`` or ``tcpin``.
        host: address to send to (udpout) or bind (udpin, tcpin).
        port: UDP/TCP port.
    """

    scheme: str
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.scheme}:{self.host}:{self.port}"


def parse_url(url: str) -> LinkUrl:
    """Parse ``udpout:HOST:PORT``, ``udpin:HOST:PORT`` or ``tcpin:HOST:PORT``.

    Raises:
        ValueError: naming the URL and what is wrong with it.
    """
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "tcpin"):
        raise ValueError(f"link URL {url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT")
    scheme, host, port_text = parts
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"link URL {url!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535 or (scheme == "udpout" and port == 0):
        raise ValueError(f"link URL {url!r}: port {port} out of range")
    return LinkUrl(scheme, host or "0.0.0.0", port)


class Link:
    """One MAVLink link: its sockets, its peers, and send/receive of raw bytes."""

    def __init__(self, url: LinkUrl) -> None:
        """Open the link's sockets.

        Raises:
            OSError: the address cannot be bound (port in use, bad host).
        """
        self.url = url
        self._peers: dict[tuple[str, int], float] = {}
        self._fixed: tuple[str, int] | None = None
        self._clients: list[socket.socket] = []
        self._listener: socket.socket | None = None
        self._udp: socket.socket | None = None
        if url.scheme == "tcpin":
            self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listener.bind((url.host, url.port))
            self._listener.listen(4)
            self._listener.setblocking(False)
            return
        self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._udp.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        if url.scheme == "udpin":
            self._udp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._udp.bind((url.host, url.port))
        else:
            self._udp.bind(("0.0.0.0", 0))
            self._fixed = (socket.gethostbyname(url.host), url.port)
        self._udp.setblocking(False)

    @property
    def local_port(self) -> int:
        """The port we receive on (ephemeral for udpout)."""
        sock = self._listener or self._udp
        assert sock is not None
        return sock.getsockname()[1]

    def sockets(self) -> list[socket.socket]:
        """Sockets to wait on for reading."""
        socks = [s for s in (self._listener, self._udp) if s is not None]
        return socks + self._clients

    def read(self, sock: socket.socket, now_s: float | None = None) -> list[tuple[bytes, int | None]]:
        """Drain one readable socket.

        Args:
            sock: one of :meth:`sockets`.
            now_s: wall clock for peer bookkeeping (default ``time.monotonic()``).

        Returns:
            (data, stream) chunks: stream None for a UDP datagram, else the id
            of the TCP client the bytes came from.
        """
        now_s = time.monotonic() if now_s is None else now_s
        out: list[tuple[bytes, int | None]] = []
        if sock is self._listener:
            self._accept()
            return out
        if sock is self._udp:
            while True:
                try:
                    data, addr = sock.recvfrom(_MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP port unreachable from a vanished peer
                    continue
                self._peers[addr[:2]] = now_s
                out.append((data, None))
            return out
        try:
            data = sock.recv(_MAX_DATAGRAM)
        except (BlockingIOError, InterruptedError):
            return out
        except OSError:
            data = b""
        if data:
            out.append((data, id(sock)))
        else:
            self._drop_client(sock)
        return out

    def _accept(self) -> None:
        assert self._listener is not None
        while True:
            try:
                client, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError, OSError):
                return
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._clients.append(client)

    def _drop_client(self, client: socket.socket) -> None:
        if client in self._clients:
            self._clients.remove(client)
        client.close()

    def send(self, data: bytes, now_s: float | None = None) -> None:
        """Send one frame to every current peer (dropped silently on socket errors)."""
        now_s = time.monotonic() if now_s is None else now_s
        if self._udp is not None:
            stale = [a for a, t in self._peers.items() if now_s - t > PEER_TIMEOUT_S]
            for addr in stale:
                del self._peers[addr]
            targets = set(self._peers)
            if self._fixed is not None:
                targets.add(self._fixed)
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

    def close(self) -> None:
        """Close every socket."""
        for sock in self.sockets():
            sock.close()
        self._clients.clear()
