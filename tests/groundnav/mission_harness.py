"""Test helpers for mission transfers: real MAVLink 2 encoding over an in-memory link
with injected loss and a fake clock (no sockets, no sleeping)."""

from __future__ import annotations

import heapq
import itertools
import random
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

GCS_SYSTEM = 255
GCS_COMPONENT = 190
VEHICLE_SYSTEM = 1
VEHICLE_COMPONENT = 1


class Endpoint:
    """One side's MAVLink encoder and decoder."""

    def __init__(self, system: int, component: int) -> None:
        self.encoder = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
        self.decoder = mavlink.MAVLink(None)

    def wire(self, msg: Any) -> bytes:
        return msg.pack(self.encoder)

    def receive(self, data: bytes) -> list[Any]:
        return self.decoder.parse_buffer(data) or []


def from_vehicle(msg: Any, system: int = VEHICLE_SYSTEM, component: int = VEHICLE_COMPONENT) -> Any:
    """The message as the GCS would decode it when `system`/`component` sent it."""
    sender = Endpoint(system, component)
    (decoded,) = Endpoint(GCS_SYSTEM, GCS_COMPONENT).receive(sender.wire(msg))
    return decoded


def from_gcs(msg: Any) -> Any:
    """The message as the vehicle would decode it from the GCS."""
    sender = Endpoint(GCS_SYSTEM, GCS_COMPONENT)
    (decoded,) = Endpoint(VEHICLE_SYSTEM, VEHICLE_COMPONENT).receive(sender.wire(msg))
    return decoded


class LossyLink:
    """Runs a GCS transfer against a vehicle-side server with loss and latency.

    Each message is dropped with probability `loss` in each direction independently,
    and delivered `latency_s` later otherwise. Time advances in `dt_s` steps.
    """

    def __init__(self, loss: float = 0.0, seed: int = 0, latency_s: float = 0.01, dt_s: float = 0.01):
        self.loss = loss
        self.rng = random.Random(seed)
        self.latency_s = latency_s
        self.dt_s = dt_s
        self.gcs = Endpoint(GCS_SYSTEM, GCS_COMPONENT)
        self.vehicle = Endpoint(VEHICLE_SYSTEM, VEHICLE_COMPONENT)
        self.sent = {"gcs": 0, "vehicle": 0}
        self.dropped = {"gcs": 0, "vehicle": 0}
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._order = itertools.count()
        self.now_s = 0.0

    def _post(self, side: str, msgs: list[Any]) -> None:
        endpoint = self.gcs if side == "gcs" else self.vehicle
        for msg in msgs:
            data = endpoint.wire(msg)
            self.sent[side] += 1
            if self.rng.random() < self.loss:
                self.dropped[side] += 1
                continue
            heapq.heappush(self._queue, (self.now_s + self.latency_s, next(self._order), side, data))

    def run(self, transfer: Any, server: Any, max_s: float = 3600.0) -> Any:
        self._post("gcs", transfer.start(self.now_s))
        while not transfer.done and self.now_s < max_s:
            self.now_s += self.dt_s
            while self._queue and self._queue[0][0] <= self.now_s:
                _, _, side, data = heapq.heappop(self._queue)
                if side == "gcs":
                    for msg in self.vehicle.receive(data):
                        self._post("vehicle", server.on_message(msg, self.now_s))
                else:
                    for msg in self.gcs.receive(data):
                        self._post("gcs", transfer.on_message(msg, self.now_s))
            self._post("vehicle", server.on_tick(self.now_s))
            self._post("gcs", transfer.on_tick(self.now_s))
        return transfer.result
