"""Who sent a request and where a reply goes: shared by every microservice."""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

from vehicle_sim.mavlink.wire import Message

#: Our MAVLink identity: system 1 unless told otherwise (``vehicle-sim run --sysid``,
#: MAV_SYS_ID), component MAV_COMP_ID_AUTOPILOT1.
DEFAULT_SYSTEM_ID = 1
OWN_COMPONENT_ID = 1


@dataclass(frozen=True, slots=True)
class Sender:
    """The origin of a received message.

    Attributes:
        link: index of the link it arrived on.
        system_id, component_id: the sender's MAVLink ids.
        peer: the transport's name for the peer on that link (a UDP address,
            a TCP stream id), None when the transport does not tell. Two ground
            stations with the same ids are still two partners when it differs.
    """

    link: int
    system_id: int
    component_id: int
    peer: Hashable | None = None


@dataclass(frozen=True, slots=True)
class Out:
    """A message to send.

    Attributes:
        msg: the message.
        broadcast: True to send on every link.
        link: the link to send on when not broadcast; None = the request's link.
        peer: only to this peer of the link (see `Sender.peer`); None = every peer.
    """

    msg: Message
    broadcast: bool = False
    link: int | None = None
    peer: Hashable | None = None


def reply(msg: Message, to: Sender) -> Out:
    """``msg`` for ``to`` alone: its link and, where the transport knows it, its peer."""
    return Out(msg, link=to.link, peer=to.peer)


def addressed_to_us(
    own_system: int,
    target_system: int,
    target_component: int,
    extra_components: tuple[int, ...] = (),
    broadcast_ok: bool = False,
) -> bool:
    """True when a targeted message is for this autopilot, by PX4's rules.

    The system must be ``own_system`` (0, "everyone", only where ``broadcast_ok``: PX4
    accepts it for a few capability requests); the component ours, 0 or one
    of ``extra_components``. A short payload is zero-filled by the parser, so
    refusing system 0 elsewhere also keeps truncated frames from commanding.
    """
    system_ok = target_system == own_system or (broadcast_ok and target_system == 0)
    return system_ok and (
        target_component in (0, OWN_COMPONENT_ID) or target_component in extra_components
    )
