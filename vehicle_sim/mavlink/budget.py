"""Per-peer request budgets: how many requests each peer may make, as a token bucket.

A request (a command, a parameter read or set, the start of a mission
transfer, a time sync) makes the vehicle work and answer; one peer's flood must
not take another's share or the vehicle's time. Each peer gets
:data:`REQUEST_BURST` requests at once and :data:`REQUEST_RATE_HZ` a second
after that, far above what QGC, MAVSDK or groundnav send; beyond it requests
are dropped (and counted by the endpoint). The table is bounded: past
:data:`MAX_PEERS` the longest-idle peer is forgotten.
"""

from __future__ import annotations

from collections.abc import Hashable

REQUEST_RATE_HZ = 50.0
REQUEST_BURST = 100.0
MAX_PEERS = 64


class RequestBudget:
    """Token buckets keyed by peer, in a bounded table (sans-IO: time is passed in)."""

    def __init__(self, rate_hz: float = REQUEST_RATE_HZ, burst: float = REQUEST_BURST, max_peers: int = MAX_PEERS) -> None:
        self.rate_hz = rate_hz
        self.burst = burst
        self.max_peers = max_peers
        self._buckets: dict[Hashable, tuple[float, float]] = {}  # peer -> (tokens, t_s), idlest first

    def allow(self, peer: Hashable, now_s: float) -> bool:
        """Spend one request of ``peer``'s budget; False when it has none left."""
        tokens, t_s = self._buckets.pop(peer, (self.burst, now_s))
        tokens = min(self.burst, tokens + max(0.0, now_s - t_s) * self.rate_hz)
        allowed = tokens >= 1.0
        self._buckets[peer] = (tokens - 1.0 if allowed else tokens, now_s)
        if len(self._buckets) > self.max_peers:
            del self._buckets[next(iter(self._buckets))]
        return allowed

    def __len__(self) -> int:
        return len(self._buckets)
