"""Booting: heartbeat MAV_STATE_BOOT while the flight computer is built.

Imports only the framing, the sockets and the heartbeat builder, so the first
heartbeat leaves within a fraction of a second of start whatever the build
then imports and compiles in its worker thread.
"""

from __future__ import annotations

import select
import threading
import time
from collections.abc import Callable, Sequence
from typing import TypeVar

from vehicle_sim.mavlink.heartbeat import build_boot_heartbeat
from vehicle_sim.mavlink.routing import DEFAULT_SYSTEM_ID
from vehicle_sim.mavlink.signing import SigningPolicy
from vehicle_sim.mavlink.transport import Link
from vehicle_sim.mavlink.wire import Decoder, Encoder

T = TypeVar("T")


class BootFailed(RuntimeError):
    """Building the flight computer raised; the message names the cause."""


def boot(
    links: Sequence[Link],
    build: Callable[[], T],
    stop: threading.Event,
    period_s: float = 1.0,
    signing: SigningPolicy | None = None,
    system_id: int = DEFAULT_SYSTEM_ID,
) -> T | None:
    """Build the vehicle in a worker thread while heartbeating MAV_STATE_BOOT.

    Args:
        links: open links; the first heartbeat goes out at once.
        build: constructs (and warms up) the vehicle.
        stop: set to abandon booting.
        period_s: heartbeat period, s.
        signing: signs the heartbeats when it holds a key.
        system_id: the system id the heartbeats carry.

    Returns:
        The vehicle, or None if ``stop`` was set first.

    Raises:
        BootFailed: ``build`` raised.
    """
    result: dict[str, object] = {}

    def work() -> None:
        try:
            result["vehicle"] = build()
        except BaseException as exc:  # reported to the main thread
            result["error"] = exc

    worker = threading.Thread(target=work, name="vehicle-build", daemon=True)
    worker.start()
    encoders = [Encoder(system_id, 1) for _ in links]
    if signing is not None:
        for link_id, encoder in enumerate(encoders):
            encoder.set_signing(signing.key, link_id, signing.now_ticks)
    decoder = Decoder()
    next_beat = time.monotonic()
    while worker.is_alive() and not stop.is_set():
        now = time.monotonic()
        if now >= next_beat:
            for link, enc in zip(links, encoders):
                link.send(enc.pack(build_boot_heartbeat()), now)
            next_beat = now + period_s
        socks = [s for link in links for s in link.sockets()]
        readable, _, _ = select.select(socks, [], [], min(0.05, max(0.0, next_beat - now)))
        for sock in readable:  # learn peers and keep buffers empty; requests wait
            for link in links:
                if sock in link.sockets():
                    for chunk in link.read(sock):
                        if chunk.addr is not None and decoder.decode_datagram(chunk.data):
                            link.add_peer(chunk.addr, now)
    if stop.is_set():
        return None
    if "error" in result:
        exc = result["error"]
        raise BootFailed(f"{type(exc).__name__}: {exc}") from exc
    return result["vehicle"]  # type: ignore[return-value]
