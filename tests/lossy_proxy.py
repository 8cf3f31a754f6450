"""A UDP proxy that makes a loopback link lossy: loss, duplication, reordering, delay.

Put it between any two MAVLink programs: side A sends to ``proxy.port`` (its address is
learned from the first datagram, as PX4 learns its partner's), side B is the fixed
address given. Each direction has its own impairments and counters, drawn from one
seeded generator so a run can be repeated::

    with FakeVehicle(...) as vehicle, LossyProxy(("127.0.0.1", vehicle.port), Impairment(loss=0.3)) as proxy:
        ... connect the ground station to udpout:127.0.0.1:{proxy.port} ...

The sans-IO transfers have an in-memory twin in ``tests/groundnav/mission_harness.py``;
this one runs real programs (groundnav's link, ``vehicle-sim run``) over real sockets.
"""

from __future__ import annotations

import heapq
import itertools
import random
import select
import socket
import threading
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Impairment:
    """What happens to each datagram in one direction.

    Attributes:
        loss: probability it is dropped.
        duplicate: probability it is delivered twice.
        reorder: probability it is held back and delivered after the next one.
        delay_s: fixed one-way delay, s.
        jitter_s: extra uniform random delay in [0, jitter_s), s (also reorders).
    """

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0


@dataclass
class DirectionStats:
    """Counters of one direction."""

    received: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    delivered: int = 0

    @property
    def loss_fraction(self) -> float:
        """Dropped over received."""
        return self.dropped / self.received if self.received else 0.0


class LossyProxy:
    """The proxy; a context manager running one thread."""

    def __init__(
        self,
        upstream: tuple[str, int],
        a_to_b: Impairment = Impairment(),
        b_to_a: Impairment | None = None,
        seed: int = 0,
    ) -> None:
        """
        Args:
            upstream: side B's address.
            a_to_b: impairment of datagrams from side A to B.
            b_to_a: impairment of the way back (default: the same as `a_to_b`).
            seed: the random generator's seed.
        """
        self.upstream = upstream
        self.impairments = {"a_to_b": a_to_b, "b_to_a": a_to_b if b_to_a is None else b_to_a}
        self.stats = {"a_to_b": DirectionStats(), "b_to_a": DirectionStats()}
        self._rng = random.Random(seed)
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back.bind(("127.0.0.1", 0))
        self.port = self._front.getsockname()[1]
        self._peer_a: tuple[str, int] | None = None
        self._held: dict[str, bytes | None] = {"a_to_b": None, "b_to_a": None}
        self._due: list[tuple[float, int, str, bytes]] = []
        self._order = itertools.count()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lossy-proxy", daemon=True)

    @property
    def url(self) -> str:
        """What side A connects to (groundnav's ``--connect``)."""
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self) -> LossyProxy:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._front.close()
        self._back.close()

    def _accept(self, direction: str, data: bytes, now: float) -> None:
        imp, stats = self.impairments[direction], self.stats[direction]
        stats.received += 1
        if self._rng.random() < imp.loss:
            stats.dropped += 1
            return
        copies = 2 if self._rng.random() < imp.duplicate else 1
        stats.duplicated += copies - 1
        held = self._held[direction]
        if held is None and self._rng.random() < imp.reorder:
            self._held[direction] = data  # goes out after the next datagram
            stats.reordered += 1
            return
        out = [data] * copies
        if held is not None:
            out.append(held)
            self._held[direction] = None
        for item in out:
            due = now + imp.delay_s + (self._rng.random() * imp.jitter_s if imp.jitter_s else 0.0)
            heapq.heappush(self._due, (due, next(self._order), direction, item))

    def _deliver(self, now: float) -> None:
        while self._due and self._due[0][0] <= now:
            _, _, direction, data = heapq.heappop(self._due)
            try:
                if direction == "a_to_b":
                    self._back.sendto(data, self.upstream)
                elif self._peer_a is not None:
                    self._front.sendto(data, self._peer_a)
                else:
                    continue
            except OSError:  # side gone (ICMP port unreachable): the datagram is lost
                continue
            self.stats[direction].delivered += 1

    def _run(self) -> None:
        sockets = [self._front, self._back]
        while not self._stop.is_set():
            now = time.monotonic()
            timeout = 0.05 if not self._due else max(0.0, min(0.05, self._due[0][0] - now))
            readable, _, _ = select.select(sockets, [], [], timeout)
            now = time.monotonic()
            for sock in readable:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self._front:
                    self._peer_a = addr
                    self._accept("a_to_b", data, now)
                else:
                    self._accept("b_to_a", data, now)
            self._deliver(time.monotonic())
