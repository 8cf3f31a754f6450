"""An endpoint, a scripted vehicle, a fake wall clock and a client that speaks to them."""

from __future__ import annotations

from collections.abc import Hashable, Sequence

from tests.mavlink.scripted_vehicle import ScriptedVehicle
from vehicle_sim.mavlink.endpoint import Endpoint
from vehicle_sim.mavlink.signing import SigningPolicy
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.wire import Decoder, Encoder, Message, mav

CLIENT_SYS, CLIENT_COMP = 245, 190
API, GCS = 0, 1


class Harness:
    """Drives an `Endpoint` over links ``(API, GCS)`` with a fake clock."""

    def __init__(
        self,
        links: Sequence[LinkKind] = (LinkKind.API, LinkKind.GCS),
        signing: SigningPolicy | None = None,
        trusted: Sequence[bool] | None = None,
        system_id: int = 1,
    ) -> None:
        self.vehicle = ScriptedVehicle()
        self.endpoint = Endpoint(self.vehicle, links, signing, trusted, system_id)
        self.now_s = 0.0
        self.client = Encoder(CLIENT_SYS, CLIENT_COMP)
        self._decoders = [Decoder() for _ in links]
        self.raw: list[tuple[int, bytes]] = []

    def send(self, msg: Message, link: int = API, peer: Hashable | None = None) -> list[Message]:
        """Deliver ``msg`` from the client; returns what the vehicle sent back at once."""
        return self.send_bytes(self.client.pack(msg), link, peer)

    def send_bytes(self, data: bytes, link: int = API, peer: Hashable | None = None) -> list[Message]:
        """Deliver raw bytes (from transport ``peer``); returns what the vehicle sent at once.

        With ``peer``, only what reached that peer: sent to it or to every peer of ``link``.
        """
        self.endpoint.receive(link, data, self.now_s, peer=peer)
        return self.collect(link, peer)

    def collect(self, link: int | None = API, peer: Hashable | None = None) -> list[Message]:
        """Decode what the endpoint queued (only ``link``'s, or all for None; see `send_bytes`)."""
        out = []
        for target, data, to in self.endpoint.drain_routed():
            self.raw.append((target, data))
            msgs = self._decoders[target].decode_datagram(data)
            if (link is None or target == link) and (peer is None or to in (None, peer)):
                out.extend(msgs)
        return out

    def advance(self, duration_s: float, step_s: float = 0.02, link: int | None = API) -> list[Message]:
        """Run the vehicle and the endpoint's timers; returns everything sent on ``link``."""
        out = []
        end = self.now_s + duration_s - 1e-9
        while self.now_s < end:
            self.now_s += step_s
            self.vehicle.step(step_s)
            self.endpoint.tick(self.now_s)
            out.extend(self.collect(link))
        return out


def of_type(msgs: list[Message], kind: str) -> list[Message]:
    """The messages of one type."""
    return [m for m in msgs if m.get_type() == kind]


def command_long(command: int, *params: float, target: tuple[int, int] = (1, 1)) -> Message:
    """COMMAND_LONG with up to 7 params (the rest NaN, as MAVSDK sends them)."""
    p = list(params) + [float("nan")] * (7 - len(params))
    return mav.MAVLink_command_long_message(target[0], target[1], command, 0, *p)


def waypoint(seq: int, north_m: float, east_m: float, alt_rel_m: float = 10.0, **fields) -> Message:
    """MISSION_ITEM_INT NAV_WAYPOINT near the scripted vehicle's home."""
    from tests.mavlink.scripted_vehicle import HOME_ALT_M, ned_to_geodetic

    lat, lon, _ = ned_to_geodetic(north_m, east_m, -alt_rel_m - HOME_ALT_M)
    values = dict(
        target_system=1, target_component=1, seq=seq, frame=6, command=16,
        current=int(seq == 0), autocontinue=1, param1=0.0, param2=3.0, param3=0.0,
        param4=float("nan"), x=round(lat * 1e7), y=round(lon * 1e7), z=alt_rel_m,
        mission_type=0,
    )  # fmt: skip
    values.update(fields)
    return mav.MAVLink_mission_item_int_message(**values)
