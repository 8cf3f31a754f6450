"""TIMESYNC and PING: answer a peer's clock and latency probes.

Timestamps are the flight computer's boot clock (the one every telemetry
``time_boot_ms``/``time_usec`` uses), so a peer's offset estimate maps our
message times onto its own clock.
"""

from __future__ import annotations

from vehicle_sim.mavlink.routing import Out, Sender
from vehicle_sim.mavlink.wire import Message, mav


def on_timesync(msg: Message, t_boot_s: float) -> list[Out]:
    """Answer a TIMESYNC request (tc1 = 0) with our time; ignore responses."""
    if msg.tc1 != 0:
        return []
    return [Out(mav.MAVLink_timesync_message(int(t_boot_s * 1e9), msg.ts1))]


def on_ping(msg: Message, sender: Sender) -> list[Out]:
    """Echo a PING request (target 0/0) back to the sender.

    A PING addressed to someone is a reply to their own probe; we never probe.
    """
    if msg.target_system != 0 or msg.target_component != 0:
        return []
    return [
        Out(mav.MAVLink_ping_message(msg.time_usec, msg.seq, sender.system_id, sender.component_id))
    ]
