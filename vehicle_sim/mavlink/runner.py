"""The real-time loop: sockets <-> endpoint, the simulation paced against the wall clock.

:func:`vehicle_sim.mavlink.boot.boot` brings the vehicle up; :class:`Runner` then steps the
simulation ``speed`` times faster than the wall clock, feeds received bytes to
the endpoint, ticks its timers on the wall clock (so every timer a peer sees is
real time whatever ``speed`` is), and prints a one-line status every few
seconds, including the speed really reached when the loop cannot keep up.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Sequence
from typing import Protocol, TextIO

from vehicle_sim.mavlink.endpoint import Endpoint
from vehicle_sim.mavlink.routing import DEFAULT_SYSTEM_ID
from vehicle_sim.mavlink.signing import SigningPolicy
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link
from vehicle_sim.mavlink.vehicle import Vehicle

STATUS_PERIOD_S = 5.0
#: Longest the loop simulates before looking at the sockets again, s of wall clock.
STEP_BUDGET_S = 0.02
#: Longest the loop sleeps in select, s (the endpoint's timer resolution).
MAX_WAIT_S = 0.005
#: Simulation debt (in wall seconds) after which the loop stops trying to catch up.
MAX_LAG_S = 0.5


class SimulatedVehicle(Vehicle, Protocol):
    """A vehicle whose simulation the loop advances one fixed step at a time."""

    @property
    def t_s(self) -> float:
        """Simulation time, s."""
        ...

    @property
    def step_s(self) -> float:
        """Length of one :meth:`step`, s of simulation time."""
        ...

    def step(self) -> None:
        """Advance the world and the flight computer by ``step_s``."""
        ...


class SimulationFailed(RuntimeError):
    """The simulation raised while stepping; the message says when and what."""


class Runner:
    """Runs one vehicle on its links until stopped.

    Args:
        vehicle: the built vehicle.
        links: open links, in the order of ``kinds``.
        kinds: each link's default stream set.
        speed: simulation seconds per wall second.
        out: where the ready line and status lines go.
        signing: the signing policy (None: no key).
        system_id: the vehicle's MAVLink system id (``--sysid``, MAV_SYS_ID).
    """

    def __init__(
        self,
        vehicle: SimulatedVehicle,
        links: Sequence[Link],
        kinds: Sequence[LinkKind],
        speed: float,
        out: TextIO,
        signing: SigningPolicy | None = None,
        system_id: int = DEFAULT_SYSTEM_ID,
    ) -> None:
        self.vehicle = vehicle
        self.links = list(links)
        self.endpoint = Endpoint(vehicle, kinds, signing, [link.trusted for link in links], system_id)
        self.speed = speed
        self.out = out
        self._sock_link: dict[socket.socket, int] = {}
        self.achieved_speed = speed

    def _print(self, line: str) -> None:
        self.out.write(line + "\n")
        self.out.flush()

    def run(self, stop: threading.Event) -> None:
        """Loop until ``stop`` is set; prints ``vehicle-sim: ready`` once streaming.

        Raises:
            SimulationFailed: the world or the flight computer raised.
        """
        vehicle, endpoint = self.vehicle, self.endpoint
        wall0 = time.monotonic()
        sim0 = vehicle.t_s
        next_status = wall0 + STATUS_PERIOD_S
        status_wall, status_sim = wall0, sim0
        ready = False
        while not stop.is_set():
            now = time.monotonic()
            self._receive(now)
            budget_end = now + STEP_BUDGET_S
            target = sim0 + (now - wall0) * self.speed
            while vehicle.t_s + 0.5 * vehicle.step_s < target and time.monotonic() < budget_end:
                try:
                    vehicle.step()
                except Exception as exc:
                    raise SimulationFailed(
                        f"at t={vehicle.t_s:.3f} s: {type(exc).__name__}: {exc}"
                    ) from exc
            if target - vehicle.t_s > MAX_LAG_S * self.speed:
                wall0, sim0 = time.monotonic(), vehicle.t_s  # cannot keep up: drop the debt
            now = time.monotonic()
            try:
                endpoint.tick(now)
            except Exception as exc:  # the vehicle's snapshot or events raised
                raise SimulationFailed(
                    f"reading the vehicle at t={vehicle.t_s:.3f} s: {type(exc).__name__}: {exc}"
                ) from exc
            self._send(now)
            if not ready:
                ready = True
                self._print("vehicle-sim: ready")
            if now >= next_status:
                self.achieved_speed = (vehicle.t_s - status_sim) / max(now - status_wall, 1e-9)
                self._print(self.status_line(now))
                status_wall, status_sim = now, vehicle.t_s
                next_status = now + STATUS_PERIOD_S
            next_step_wall = wall0 + (vehicle.t_s + vehicle.step_s - sim0) / self.speed
            self._wait(min(MAX_WAIT_S, max(0.0, next_step_wall - time.monotonic())))

    def status_line(self, now_s: float) -> str:
        """One line: sim time, real speed, mode, arming, altitude, link counters."""
        snap = self.vehicle.snapshot()
        stats = self.endpoint.stats
        silence = self.endpoint.gcs_silence_s(now_s)
        gcs = "none" if silence is None else f"{silence:.1f}s"
        lag = "" if self.achieved_speed >= 0.95 * self.speed else f" (asked x{self.speed:g})"
        return (
            f"vehicle-sim: t={snap.t_boot_s:7.1f}s x{self.achieved_speed:.2f}{lag}"
            f" {snap.mode.name} {'ARMED' if snap.armed else 'disarmed'}"
            f" alt={snap.alt_rel_m:5.1f}m item={snap.mission_seq} {snap.mission_state.name}"
            f" gcs_hb={gcs} rx={stats.frames_ok} bad={stats.frames_bad} tx={stats.sent}"
            + self._signing_status()
        )

    def _signing_status(self) -> str:
        """`` signed refused=N (n reason, ...)`` with a key, else nothing."""
        signing = self.endpoint.signing
        if signing.key is None:
            return ""
        reasons = ", ".join(f"{n} {reason.value}" for reason, n in signing.dropped.items() if n)
        return f" signed refused={self.endpoint.stats.signing_dropped}" + (f" ({reasons})" if reasons else "")

    def _receive(self, now_s: float) -> None:
        socks = self._sockets()
        if not socks:
            return
        readable, _, _ = select.select(socks, [], [], 0)
        self._read(readable, now_s)

    def _wait(self, timeout_s: float) -> None:
        socks = self._sockets()
        readable, _, _ = select.select(socks, [], [], timeout_s)
        self._read(readable, time.monotonic())

    def _sockets(self) -> list[socket.socket]:
        self._sock_link = {s: i for i, link in enumerate(self.links) for s in link.sockets()}
        return list(self._sock_link)

    def _read(self, readable: list[socket.socket], now_s: float) -> None:
        for sock in readable:
            index = self._sock_link.get(sock)
            if index is None:
                continue
            link = self.links[index]
            for chunk in link.read(sock):
                accepted = self.endpoint.receive(index, chunk.data, now_s, chunk.stream, chunk.addr)
                if accepted and chunk.addr is not None:
                    link.add_peer(chunk.addr, now_s)
            for stream in link.drain_closed_streams():
                self.endpoint.close_stream(index, stream)

    def _send(self, now_s: float) -> None:
        for index, frame, peer in self.endpoint.drain_routed():
            if peer is None:
                self.links[index].send(frame, now_s)
            else:
                self.links[index].send_to(frame, peer)
