"""The MAVLink link: the only groundnav module that imports pymavlink's ``mavutil``.

``mavutil`` supplies the transports users know by URL (``udpin:``, ``udpout:``,
``tcp:``, ``tcpin:``, serial devices); framing, MAVLink version, sequence numbers
and the tlog are ours (`groundnav.link.messages`, `groundnav.link.tlog`), so the
wire version is the `LinkConfig.mavlink2` argument and no environment variable is
read. `open_link` returns a started `MavlinkLink`: a receive thread that never
raises (corrupt frames are dropped and counted), a 1 Hz GCS heartbeat, per-vehicle
link quality (`groundnav.link.monitor`), subscriber callbacks and a tlog of every
frame in and out. With a key it signs and checks frames (`groundnav.link.signing`).
Sockets bind localhost unless the URL names another address; a listening UDP link
answers at most `MAX_PEERS` senders of valid MAVLink, not whoever sent a datagram.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from groundnav.config import LinkConfig
from groundnav.link import messages as mav
from groundnav.link.monitor import LinkEvent, LinkEventKind, LinkMonitor, LinkStats
from groundnav.link.signing import LinkSigning, SigningKeyError, load_key
from groundnav.link.tlog import TlogWriter

logger = logging.getLogger(__name__)

MessageCallback = Callable[[Any, float], None]
EventCallback = Callable[[LinkEvent], None]

_RECV_CHUNK_BYTES = 65535
_SELECT_TIMEOUT_S = 0.05
#: Datagrams / reads drained per loop before the monitor tick and heartbeat check.
_MAX_READS_PER_TICK = 64
_UDP_RCVBUF_BYTES = 1 << 20
_NETWORK_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")
_ACCEPTED_URLS = (
    "expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
    "or a serial DEVICE[,BAUD], e.g. udpin:127.0.0.1:14550"
)
#: Peers a listening UDP link answers at most, and how long a silent one is kept, s.
MAX_PEERS = 16
PEER_TIMEOUT_S = 10.0
#: Our signature link id: per process, so two groundnav processes with the same ids keep
#: separate timestamp streams at the vehicle.
_LINK_ID = os.getpid() & 0xFF


class LinkError(OSError):
    """The connection URL is invalid or the transport cannot be opened."""


def open_link(
    config: LinkConfig,
    tlog: TlogWriter | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> MavlinkLink:
    """Open the transport named by ``config.url`` and start receiving and heartbeating.

    Args:
        config: URL, our ids, MAVLink version, heartbeat period and timeout.
        tlog: where to record every frame in and out (None: no recording).
        clock: monotonic time source, s.

    Returns:
        The running link; close it with `MavlinkLink.close` (or use it as a context manager).

    Raises:
        LinkError: malformed URL, port in use, host unreachable, device missing.
    """
    key = None
    if config.signing_key:
        try:
            key = load_key(config.signing_key)
        except SigningKeyError as exc:
            raise LinkError(str(exc)) from None
    conn = _open_transport(config)
    link = MavlinkLink(conn, config, tlog=tlog, clock=clock, key=key)
    link.start()
    return link


def _open_transport(config: LinkConfig) -> Any:
    from pymavlink import mavutil  # deferred: mavutil's import has side effects of its own

    url = config.url.strip()
    if url.startswith(("udpin::", "udp::", "tcpin::")):  # an empty host means localhost, not every interface
        scheme, _, port = url.split(":", 2)
        url = f"{scheme}:127.0.0.1:{port}"
    problem = url_problem(url)
    if problem:
        raise LinkError(f"bad connection URL {url!r}: {problem}; {_ACCEPTED_URLS}")
    baud = config.baud
    if url.startswith(("udpin:", "udp:")):
        _check_port_free(url, socket.SOCK_DGRAM)
    elif url.startswith("tcpin:"):
        _check_port_free(url, socket.SOCK_STREAM)
    elif not url.startswith(_NETWORK_PREFIXES):
        url, baud = _serial_device(url, baud)
    try:
        # mavutil prints retry chatter on stdout; keep stdout clean for --json output.
        with contextlib.redirect_stdout(sys.stderr):
            conn = mavutil.mavlink_connection(
                url,
                baud=baud,
                source_system=config.source_system,
                source_component=config.source_component,
                retries=1,
            )
    except Exception as exc:  # socket.gaierror, OSError, serial.SerialException, ValueError
        raise LinkError(f"cannot open {url!r}: {exc}") from None
    sock = getattr(conn, "port", None)
    if url.startswith(("udpin:", "udpout:", "udp:")) and isinstance(sock, socket.socket):
        # Room for bursts (a mission download, a telemetry spike) while the thread is descheduled.
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _UDP_RCVBUF_BYTES)
        if url.startswith("udpout:"):
            _bind_source(conn, sock, url)
        else:
            # mavutil binds with SO_REUSEADDR; clearing it now makes any later bind of
            # this port fail instead of sharing (or stealing) the vehicle's datagrams.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 0)
    # pymavlink's own parser is never used: stop it switching versions via os.environ.
    conn.first_byte = False
    # TCP end-of-file handlers print on stdout; the receive loop handles EOF itself.
    conn.handle_eof = _ignore
    conn.handle_disconnect = _ignore
    return conn


def url_problem(url: str) -> str:
    """What is wrong with a connection URL, or "" when it has a form mavutil opens.

    Checked here so a typo gets a plain answer instead of mavutil's own exception
    (``bogus:xyz`` was opened as a serial device at baud "xyz").
    """
    prefix, colon, rest = url.partition(":")
    if url.startswith(_NETWORK_PREFIXES):
        host, _, port = rest.rpartition(":")
        if not host:
            return f"{prefix}: needs HOST:PORT"
        if not port.isdigit():
            return f"port {port!r} is not a number"
        if not 0 <= int(port) <= 65535:
            return f"port {port} is outside 0..65535"
        return ""
    if colon and not (prefix.startswith("/") or len(prefix) == 1):  # "/dev/ttyUSB0" or a Windows "C:" path
        return f"unknown connection type {prefix + colon!r}"
    device, comma, baud = url.partition(",")
    if comma and not _baud_ok(baud):
        return f"baud {baud!r} of {device} is not a whole number in {_BAUD_RANGE[0]}..{_BAUD_RANGE[1]} (radios: 57600, 115200)"
    return ""


_BAUD_RANGE = (1200, 4_000_000)


def _baud_ok(text: str) -> bool:
    return text.isdigit() and _BAUD_RANGE[0] <= int(text) <= _BAUD_RANGE[1]


def _serial_device(url: str, baud: int) -> tuple[str, int]:
    """(device, baud) of a ``DEVICE[,BAUD]`` URL, checked so the error says what is missing.

    The device is named alone to mavutil (which would otherwise split a comma itself
    and hand pyserial the baud as text).
    """
    device, comma, baud_text = url.partition(",")
    try:
        import serial  # noqa: F401 - pyserial, which mavutil opens devices with
    except ImportError:
        raise LinkError(f"cannot open {url!r}: serial devices need pyserial (pip install pyserial)") from None
    if not os.path.exists(device):
        raise LinkError(
            f"cannot open {url!r}: no such device {device} (is the radio plugged in? see ls /dev/tty*); {_ACCEPTED_URLS}"
        )
    return device, int(baud_text) if comma else baud


def _bind_source(conn: Any, sock: socket.socket, url: str) -> None:
    """Bind a udpout socket to the one local address that routes to its target.

    Unbound, the first send binds 0.0.0.0 and anyone who can reach any of the
    machine's addresses can talk to the link; for a loopback target this binds
    127.0.0.1.
    """
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.connect(conn.destination_addr)  # a route lookup; nothing is sent
        sock.bind((probe.getsockname()[0], 0))
    except OSError as exc:
        conn.close()
        raise LinkError(f"cannot open {url!r}: cannot bind towards {conn.destination_addr[0]} ({exc})") from None
    finally:
        probe.close()


def _check_port_free(url: str, kind: socket.SocketKind) -> None:
    """Refuse a listening port another program already holds.

    mavutil binds with SO_REUSEADDR, so a second UDP listener would succeed and then
    silently share (or steal) the vehicle's datagrams; a probe bind without it fails
    when the port is taken. (For TCP the option never lets two listeners share a port.)
    """
    host, _, port = url.split(":", 1)[1].rpartition(":")
    what = "UDP" if kind == socket.SOCK_DGRAM else "TCP"
    probe = socket.socket(socket.AF_INET, kind)
    if kind == socket.SOCK_STREAM:  # as mavutil binds it: TIME_WAIT leftovers are no conflict
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        probe.bind((host, int(port)))
    except OSError as exc:
        raise LinkError(
            f"cannot open {url!r}: {what} port {port} is already in use ({exc.strerror}); is another ground "
            "station listening? Use another port, or udpout:/tcp: to reach the vehicle"
        ) from None
    finally:
        probe.close()


def _ignore() -> None:
    return None


class MavlinkLink:
    """A running MAVLink connection. Thread-safe: `send` may be called from any thread."""

    def __init__(
        self,
        conn: Any,
        config: LinkConfig,
        tlog: TlogWriter | None = None,
        clock: Callable[[], float] = time.monotonic,
        key: bytes | None = None,
        wall_clock: Callable[[], float] = time.time,
    ) -> None:
        """Wrap an opened mavutil connection; call `start` to run it (`open_link` does both).

        ``key`` signs everything we send and checks what we receive (`groundnav.link.signing`).
        """
        self.config = config
        self.tlog = tlog
        self._conn = conn
        self._clock = clock
        self.signing = LinkSigning(key, wall_clock)
        self._encoder = mav.Encoder(config.source_system, config.source_component, config.mavlink2)
        self._encoder.set_signing(key, _LINK_ID, self.signing.now_ticks)
        self.unsigned_refused = 0
        """Messages not sent because the vehicle signs and we have no key."""
        self._parser = mav.Parser()
        self._datagrams = config.url.strip().startswith(("udp", "mcast:"))
        self._udp_server = getattr(conn, "udp_server", False) is True and isinstance(conn.port, socket.socket)
        self._peers: dict[tuple[str, int], float] = {}
        self._monitor = LinkMonitor(config.heartbeat_timeout_s, config.rate_window_s)
        self._send_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._vehicle_seen = threading.Condition(self._state_lock)
        self._subscribers: list[MessageCallback] = []
        self._event_subscribers: list[EventCallback] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._next_heartbeat_s = 0.0
        self.messages_sent = 0
        self.messages_received = 0
        self.callback_errors = 0
        self.transport_errors = 0

    # -- lifecycle ---------------------------------------------------------------------------

    def start(self) -> None:
        """Start the receive/heartbeat thread (once)."""
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="mavlink-rx", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread, close the transport and flush the tlog (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        with contextlib.suppress(Exception):
            self._conn.close()
        if self.tlog is not None:
            self.tlog.close()

    def __enter__(self) -> MavlinkLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- sending -----------------------------------------------------------------------------

    def set_key(self, key: bytes | None) -> None:
        """Sign and check with ``key`` from the next frame on (after SETUP_SIGNING)."""
        with self._send_lock, self._state_lock:
            self._encoder.set_signing(key, _LINK_ID, self.signing.now_ticks)
            self.signing.set_key(key)

    def send(self, msg: Any) -> None:
        """Encode and transmit one message (also recorded in the tlog).

        Nothing is sent, not even a heartbeat, to a vehicle that signs when we have no key.
        """
        with self._send_lock:
            if not self.signing.may_send:
                self.unsigned_refused += 1
                return
            frame = self._encoder.encode(msg)
            try:
                self._conn.write(frame)
            except Exception as exc:  # a dead socket or device must not kill the caller
                self.transport_errors += 1
                logger.debug("write failed: %s", exc)
                return
            self.messages_sent += 1
        if self.tlog is not None:
            self.tlog.write(frame)

    def send_all(self, msgs: list[Any]) -> None:
        """Send several messages in order."""
        for msg in msgs:
            self.send(msg)

    def send_heartbeat(self) -> None:
        """Send one GCS HEARTBEAT (MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE)."""
        self.send(
            mav.make(
                "HEARTBEAT",
                type=mav.const("MAV_TYPE_GCS"),
                autopilot=mav.const("MAV_AUTOPILOT_INVALID"),
                base_mode=0,
                custom_mode=0,
                system_status=mav.const("MAV_STATE_ACTIVE"),
                mavlink_version=3,
            )
        )

    # -- receiving ---------------------------------------------------------------------------

    def subscribe(self, callback: MessageCallback) -> Callable[[], None]:
        """Call ``callback(msg, now_s)`` on the receive thread for every valid message.

        Returns:
            A function that removes the subscription.
        """
        with self._state_lock:
            self._subscribers = [*self._subscribers, callback]

        def unsubscribe() -> None:
            with self._state_lock:
                self._subscribers = [c for c in self._subscribers if c is not callback]

        return unsubscribe

    def subscribe_events(self, callback: EventCallback) -> Callable[[], None]:
        """Call ``callback(event)`` on the receive thread for link found/lost/regained."""
        with self._state_lock:
            self._event_subscribers = [*self._event_subscribers, callback]

        def unsubscribe() -> None:
            with self._state_lock:
                self._event_subscribers = [c for c in self._event_subscribers if c is not callback]

        return unsubscribe

    def now_s(self) -> float:
        """The link's clock, s."""
        return self._clock()

    def vehicles(self) -> list[int]:
        """System ids of the vehicles heard so far."""
        with self._state_lock:
            return self._monitor.vehicles()

    def stats(self, sysid: int) -> LinkStats | None:
        """Link quality of one system now, or None if never heard."""
        with self._state_lock:
            return self._monitor.stats(sysid, self._clock())

    @property
    def local_address(self) -> tuple[str, int] | None:
        """Our socket's (host, port), e.g. the port chosen for ``udpin:127.0.0.1:0``; None for serial."""
        sock = getattr(self._conn, "listen", None) or getattr(self._conn, "port", None)
        try:
            return sock.getsockname()[:2]
        except (AttributeError, OSError):
            return None

    @property
    def bad_frames(self) -> int:
        """Corrupt frames or garbage runs dropped so far."""
        return self._parser.bad_frames

    @property
    def unknown_frames(self) -> int:
        """Well-formed frames of unknown message ids dropped so far."""
        return self._parser.unknown_frames

    def wait_vehicle(self, timeout_s: float, sysid: int | None = None) -> int | None:
        """Block until a vehicle (or the given `sysid`) has sent a heartbeat.

        Returns:
            Its system id, or None on timeout.
        """
        deadline = time.monotonic() + timeout_s
        with self._vehicle_seen:
            while True:
                found = [s for s in self._monitor.vehicles() if sysid is None or s == sysid]
                if found:
                    return found[0]
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._vehicle_seen.wait(remaining)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self._service_once()
            except Exception as exc:  # the receive loop never dies
                self.transport_errors += 1
                logger.debug("receive loop error: %s", exc)
                self._stop.wait(0.1)

    def _service_once(self) -> None:
        now = self._clock()
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + self.config.heartbeat_period_s
            self.send_heartbeat()
        readable = self._conn.select(_SELECT_TIMEOUT_S)
        events: list[LinkEvent] = []
        now = self._clock()
        for i in range(_MAX_READS_PER_TICK if readable else 0):
            data, addr = self._recv()
            if not data:
                if i == 0:
                    self._on_empty_read()
                break
            now = self._clock()
            msgs = self._parser.feed(bytes(data))
            if self._datagrams:
                self._parser.end_datagram()
            with self._state_lock:
                msgs = [m for m in msgs if self.signing.accept(m)]
            if msgs:
                if addr is not None:
                    self._add_peer(addr, now)
                self._dispatch(msgs, now, time.time(), events)
        if self._udp_server:
            self._expire_peers(now)
        with self._state_lock:
            events.extend(self._monitor.on_tick(now))
        self._emit(events)

    def _recv(self) -> tuple[bytes, tuple[str, int] | None]:
        """One read: (bytes, sender) — the sender only for a listening UDP link."""
        if not self._udp_server:
            data = self._conn.recv(_RECV_CHUNK_BYTES)
            if isinstance(data, str):  # mavutil returns "" when nothing is waiting
                data = data.encode("latin-1")
            return data, None
        try:
            data, addr = self._conn.port.recvfrom(_RECV_CHUNK_BYTES)
        except OSError:  # nothing waiting, or an ICMP error from a vanished peer
            return b"", None
        return data, addr[:2]

    @property
    def peers(self) -> tuple[tuple[str, int], ...]:
        """Who a listening UDP link sends to: senders of valid MAVLink heard in the last 10 s."""
        return tuple(self._peers)

    def _add_peer(self, addr: tuple[str, int], now: float) -> None:
        """Answer ``addr``, which sent valid MAVLink (mavutil would answer any datagram, forever)."""
        self._peers.pop(addr, None)
        self._peers[addr] = now
        if len(self._peers) > MAX_PEERS:
            del self._peers[next(iter(self._peers))]
        self._conn.clients = set(self._peers)  # what mavutil's write sends to

    def _expire_peers(self, now: float) -> None:
        stale = [a for a, t in self._peers.items() if now - t > PEER_TIMEOUT_S]
        for addr in stale:
            del self._peers[addr]
        if stale:
            self._conn.clients = set(self._peers)

    def _on_empty_read(self) -> None:
        """Readable but no bytes: a TCP peer closed (or a UDP error); never busy-loop."""
        conn = self._conn
        listener = getattr(conn, "listen", None)
        if listener is not None and getattr(conn, "port", None) is not None:
            # tcpin: drop the dead client and accept the next one
            with contextlib.suppress(Exception):
                conn.port.close()
            conn.port = None
            conn.fd = listener.fileno()
        self._stop.wait(0.05)

    def _dispatch(self, msgs: list[Any], now: float, t_unix: float, events: list[LinkEvent]) -> None:
        tlog = self.tlog
        with self._state_lock:
            for msg in msgs:
                events.extend(self._monitor.on_message(msg, now))
            if any(e.kind is LinkEventKind.FOUND for e in events):
                self._vehicle_seen.notify_all()
            subscribers = self._subscribers
        self.messages_received += len(msgs)
        for msg in msgs:
            if tlog is not None:
                tlog.write(msg.get_msgbuf(), t_unix)
            for callback in subscribers:
                try:
                    callback(msg, now)
                except Exception:
                    self.callback_errors += 1
                    logger.exception("message subscriber failed on %s", msg.get_type())

    def _emit(self, events: list[LinkEvent]) -> None:
        if not events:
            return
        with self._state_lock:
            subscribers = self._event_subscribers
        for event in events:
            for callback in subscribers:
                try:
                    callback(event)
                except Exception:
                    self.callback_errors += 1
                    logger.exception("event subscriber failed on %s", event)
