"""Link quality per vehicle, sans-IO: sequence gaps, message rates, heartbeat age, loss/regain.

`LinkMonitor.on_message(msg, now_s)` is fed every decoded message and
`LinkMonitor.on_tick(now_s)` is called often (every 0.1 s or so); both return the
`LinkEvent` s that happened. Time is an argument, so tests use a fake clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType
from typing import Any

#: HEARTBEAT `type` values that are not vehicles (GCS, onboard computer, gimbal, ADS-B, camera...).
_NON_VEHICLE_TYPES = frozenset({6, 18, 26, 27, 30, 31})
_MAV_AUTOPILOT_INVALID = 8


class LinkEventKind(Enum):
    """What happened to a vehicle's link."""

    FOUND = "found"
    LOST = "lost"
    REGAINED = "regained"


@dataclass(frozen=True)
class LinkEvent:
    """A change of link state.

    Attributes:
        kind: found (first heartbeat), lost (heartbeat timeout) or regained.
        sysid: the vehicle's system id.
        t_s: monotonic time of the event, s.
        heartbeat_age_s: time since the previous heartbeat when the event fired, s.
    """

    kind: LinkEventKind
    sysid: int
    t_s: float
    heartbeat_age_s: float

    def describe(self) -> str:
        """One line for a terminal or a banner."""
        if self.kind is LinkEventKind.LOST:
            return f"vehicle {self.sysid}: link lost (no heartbeat for {self.heartbeat_age_s:.1f} s)"
        if self.kind is LinkEventKind.REGAINED:
            return f"vehicle {self.sysid}: link regained after {self.heartbeat_age_s:.1f} s"
        return f"vehicle {self.sysid}: connected"


@dataclass(frozen=True)
class LinkStats:
    """One vehicle's link quality at an instant.

    Attributes:
        sysid: system id.
        connected: a heartbeat arrived within the timeout.
        messages_received: valid messages counted from this system.
        messages_lost: messages missing from sequence-number gaps.
        loss_pct: lost / (received + lost) * 100 over the session.
        heartbeat_age_s: time since the last HEARTBEAT, s (inf before the first).
        rates_hz: message rate per message name over the last rate window, Hz.
        total_rate_hz: all messages from this system, Hz.
        lost_count: how many times the link was declared lost.
    """

    sysid: int
    connected: bool
    messages_received: int
    messages_lost: int
    loss_pct: float
    heartbeat_age_s: float
    rates_hz: MappingProxyType
    total_rate_hz: float
    lost_count: int


class _VehicleLink:
    __slots__ = (
        "sysid", "last_seq", "received", "lost", "last_heartbeat_s", "connected", "is_vehicle",
        "window_counts", "window_start_s", "rates_hz", "lost_count",
    )

    def __init__(self, sysid: int, now_s: float) -> None:
        self.sysid = sysid
        self.last_seq: dict[int, int] = {}
        self.received = 0
        self.lost = 0
        self.last_heartbeat_s: float | None = None
        self.connected = False
        self.is_vehicle = False
        self.window_counts: dict[str, int] = {}
        self.window_start_s = now_s
        self.rates_hz: dict[str, float] = {}
        self.lost_count = 0


def is_vehicle_heartbeat(msg: Any) -> bool:
    """True for a HEARTBEAT sent by a vehicle's autopilot (not a GCS, camera, gimbal...)."""
    return msg.type not in _NON_VEHICLE_TYPES and msg.autopilot != _MAV_AUTOPILOT_INVALID


class LinkMonitor:
    """Tracks every system heard on a link; not thread-safe (the link's receive thread owns it)."""

    def __init__(self, heartbeat_timeout_s: float = 3.0, rate_window_s: float = 1.0) -> None:
        """Args:
            heartbeat_timeout_s: declare the link lost this long after the last heartbeat, s.
            rate_window_s: message rates are counts over windows this long, s.
        """
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.rate_window_s = rate_window_s
        self._systems: dict[int, _VehicleLink] = {}

    def on_message(self, msg: Any, now_s: float) -> list[LinkEvent]:
        """Count one decoded message; returns FOUND/REGAINED events on vehicle heartbeats."""
        sysid = msg.get_srcSystem()
        link = self._systems.get(sysid)
        if link is None:
            link = self._systems[sysid] = _VehicleLink(sysid, now_s)
        compid = msg.get_srcComponent()
        seq = msg.get_seq()
        last = link.last_seq.get(compid)
        if last is not None:
            gap = (seq - last - 1) % 256
            # A gap of 255 is a repeated frame (or a restart); count it as neither.
            if gap != 255:
                link.lost += gap
        link.last_seq[compid] = seq
        link.received += 1
        name = msg.get_type()
        counts = link.window_counts
        counts[name] = counts.get(name, 0) + 1
        if name == "HEARTBEAT" and is_vehicle_heartbeat(msg):
            return self._on_heartbeat(link, now_s)
        return []

    def _on_heartbeat(self, link: _VehicleLink, now_s: float) -> list[LinkEvent]:
        previous = link.last_heartbeat_s
        link.last_heartbeat_s = now_s
        link.is_vehicle = True
        if link.connected:
            return []
        link.connected = True
        if previous is None:
            return [LinkEvent(LinkEventKind.FOUND, link.sysid, now_s, 0.0)]
        return [LinkEvent(LinkEventKind.REGAINED, link.sysid, now_s, now_s - previous)]

    def on_tick(self, now_s: float) -> list[LinkEvent]:
        """Roll rate windows and check heartbeat timeouts; returns LOST events."""
        events = []
        for link in self._systems.values():
            elapsed = now_s - link.window_start_s
            if elapsed >= self.rate_window_s:
                link.rates_hz = {name: n / elapsed for name, n in link.window_counts.items()}
                link.window_counts = {}
                link.window_start_s = now_s
            if link.connected and link.last_heartbeat_s is not None:
                age = now_s - link.last_heartbeat_s
                if age > self.heartbeat_timeout_s:
                    link.connected = False
                    link.lost_count += 1
                    events.append(LinkEvent(LinkEventKind.LOST, link.sysid, now_s, age))
        return events

    def vehicles(self) -> list[int]:
        """System ids that have sent a vehicle heartbeat, in order of appearance."""
        return [sysid for sysid, link in self._systems.items() if link.is_vehicle]

    def stats(self, sysid: int, now_s: float) -> LinkStats | None:
        """The link quality of one system, or None if it was never heard."""
        link = self._systems.get(sysid)
        if link is None:
            return None
        total = link.received + link.lost
        age = float("inf") if link.last_heartbeat_s is None else now_s - link.last_heartbeat_s
        return LinkStats(
            sysid=sysid,
            connected=link.connected,
            messages_received=link.received,
            messages_lost=link.lost,
            loss_pct=100.0 * link.lost / total if total else 0.0,
            heartbeat_age_s=age,
            rates_hz=MappingProxyType(dict(link.rates_hz)),
            total_rate_hz=sum(link.rates_hz.values()),
            lost_count=link.lost_count,
        )
