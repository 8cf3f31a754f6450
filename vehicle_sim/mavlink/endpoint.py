"""The vehicle's MAVLink endpoint: every microservice behind one sans-IO object.

Feed it received bytes per link with :meth:`Endpoint.receive`, call
:meth:`Endpoint.tick` often (it reads one vehicle snapshot and runs every
timer on the wall clock you pass), and send what :meth:`Endpoint.drain`
returns (or :meth:`Endpoint.drain_routed`, for a transport that can address
one peer of a link: a reply meant for one ground station then reaches it alone).
Nothing a peer sends can raise out of :meth:`receive`: undecodable
frames, messages for another system or component, and messages a handler
choked on are dropped and counted in :attr:`Endpoint.stats`. With a signing
key (:mod:`vehicle_sim.mavlink.signing`) every frame sent is signed and
:meth:`receive` lets in only what the signing policy accepts; SETUP_SIGNING
changes the key.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

from vehicle_sim.mavlink.budget import RequestBudget
from vehicle_sim.mavlink.commands import CommandService
from vehicle_sim.mavlink.ftp import FtpService
from vehicle_sim.mavlink.heartbeat import HeartbeatService, build_heartbeat
from vehicle_sim.mavlink.identity import build_autopilot_version
from vehicle_sim.mavlink.metadata import build_component_metadata, ftp_files
from vehicle_sim.mavlink.mission import MissionService
from vehicle_sim.mavlink.odometry import external_pose
from vehicle_sim.mavlink.params import ParamService
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.routing import DEFAULT_SYSTEM_ID, Out, Sender, addressed_to_us
from vehicle_sim.mavlink.signing import Drop, SigningPolicy, is_signed
from vehicle_sim.mavlink.statustext import StatusTextService
from vehicle_sim.mavlink.streams import LinkKind, StreamScheduler
from vehicle_sim.mavlink.telemetry import BUILDERS, gps_global_origin
from vehicle_sim.mavlink.timesync import on_ping, on_timesync
from vehicle_sim.mavlink.vehicle import ItemReached, StatusMessage, Vehicle
from vehicle_sim.mavlink.wire import MAVLINK_MSG_ID_COMPONENT_METADATA, Decoder, Encoder, Message, mav

log = logging.getLogger(__name__)

#: Mission messages may also target the mission-planner component (PX4 accepts it).
_MISSION_EXTRA_COMPONENTS = (mav.MAV_COMP_ID_MISSIONPLANNER,)
_MISSION_TYPES = frozenset(
    {
        "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT",
    }
)  # fmt: skip
_PARAM_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
#: Requests that cost a peer budget (answers within a transfer, heartbeats and the like do not).
_REQUESTS = _PARAM_TYPES | {
    "COMMAND_LONG", "COMMAND_INT", "MISSION_REQUEST_LIST", "MISSION_COUNT", "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT", "TIMESYNC", "PING", "SET_MODE",
}  # fmt: skip
#: Commands PX4 also accepts addressed to every system (target_system 0).
_BROADCAST_COMMANDS = frozenset(
    {mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mav.MAV_CMD_REQUEST_PROTOCOL_VERSION}
)


@dataclass
class EndpointStats:
    """Counters for the status line and tests.

    Attributes:
        frames_ok: messages decoded.
        frames_bad: frames dropped by the decoder (bad CRC, unknown id, truncated).
        own_echo: messages carrying our own system and component id (a loop or an impostor).
        wrong_target: messages addressed to another system or component.
        over_budget: requests dropped because their peer spent its budget.
        handler_errors: messages whose handler raised (a bug; logged).
        encode_errors: outgoing messages that could not be packed (a bug; logged).
        sent: messages queued for sending.
        signing_dropped: messages refused by the signing policy (per reason in
            :attr:`Endpoint.signing`'s ``dropped``).
        odometry_refused: ODOMETRY from a member of this vehicle that cannot be flown on
            (the first reason is said in STATUSTEXT).
    """

    frames_ok: int = 0
    frames_bad: int = 0
    own_echo: int = 0
    wrong_target: int = 0
    over_budget: int = 0
    handler_errors: int = 0
    encode_errors: int = 0
    sent: int = 0
    signing_dropped: int = 0
    odometry_refused: int = 0


class Endpoint:
    """All vehicle-side microservices over a fixed set of links.

    Args:
        vehicle: the flight computer behind the narrow interface.
        link_kinds: one entry per link, its default stream set; links are
            addressed by index.
        signing: the signing policy (default: no key, Unix wall clock).
        trusted: per link, whether only this machine can reach it (where an
            unsigned SETUP_SIGNING may install the first key); default none.
        system_id: our MAVLink system id (MAV_SYS_ID): what we send as and answer to.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        link_kinds: Sequence[LinkKind],
        signing: SigningPolicy | None = None,
        trusted: Sequence[bool] | None = None,
        system_id: int = DEFAULT_SYSTEM_ID,
    ) -> None:
        self.vehicle = vehicle
        self.system_id = system_id
        self.stats = EndpointStats()
        n = len(link_kinds)
        self.signing = signing if signing is not None else SigningPolicy(None, time.time)
        self._trusted = list(trusted) if trusted is not None else [False] * n
        self._reported: set[Drop] = set()
        self._decoders = [Decoder() for _ in range(n)]
        self._streams: dict[tuple[int, int], Decoder] = {}
        self._encoders = [Encoder(system_id, 1) for _ in range(n)]
        self._apply_key()
        self._schedulers = {i: StreamScheduler(kind) for i, kind in enumerate(link_kinds)}
        self._budget = RequestBudget()
        self._text = StatusTextService()
        self._heartbeat = HeartbeatService()
        self._mission = MissionService(vehicle, self._text)
        self._params = ParamService(vehicle.params, self._text)
        self._files = ftp_files()
        self._ftp = FtpService(self._files)
        self._commands = CommandService(
            vehicle, self._mission, self._text, self._schedulers, self._one_shot
        )
        self._out: list[tuple[int, bytes, Hashable | None]] = []
        self._origin_said: tuple[float, float, float] | None = None
        self._imu_said: dict[int, float] = {}  # link -> the IMU sample time its last HIGHRES_IMU carried

    # ----- I/O boundary ---------------------------------------------------

    def receive(
        self,
        link: int,
        data: bytes,
        now_s: float,
        stream: int | None = None,
        peer: Hashable | None = None,
    ) -> bool:
        """Process bytes received on ``link``.

        Args:
            link: link index.
            data: one UDP datagram, or a chunk of a byte stream.
            now_s: wall clock, s.
            stream: None for a datagram, else an id of the byte stream (one per
                TCP client) so interleaved clients never share a parser.
            peer: who sent it on that link (a UDP source address); a stream is
                its own peer. Services tell partners apart by it.

        Returns:
            True when ``data`` held at least one message we accepted, so its
            sender may be answered as a peer.
        """
        if stream is None:
            decoder = self._decoders[link]
        else:
            decoder = self._streams.setdefault((link, stream), Decoder())
        bad_before = decoder.stats.frames_bad
        msgs = decoder.decode_datagram(data) if stream is None else decoder.decode_stream(data)
        self.stats.frames_bad += decoder.stats.frames_bad - bad_before
        self.stats.frames_ok += len(msgs)
        if peer is None:
            peer = stream
        accepted = False
        for msg in msgs:
            try:
                accepted = self._dispatch(msg, link, peer, now_s) or accepted
            except Exception:  # a handler bug must not take the link down
                self.stats.handler_errors += 1
                log.exception("handler failed on %s", msg.get_type())
        return accepted

    @property
    def open_streams(self) -> int:
        """Byte-stream parsers held (one per live TCP client)."""
        return len(self._streams)

    def close_stream(self, link: int, stream: int) -> None:
        """Free the parser of a byte stream whose connection closed."""
        self._streams.pop((link, stream), None)

    def drain(self) -> list[tuple[int, bytes]]:
        """(link, frame bytes) queued since the last call, for every peer of the link."""
        return [(link, frame) for link, frame, _ in self.drain_routed()]

    def drain_routed(self) -> list[tuple[int, bytes, Hashable | None]]:
        """(link, frame bytes, peer) queued since the last call; peer None = every peer."""
        out, self._out = self._out, []
        return out

    def gcs_silence_s(self, now_s: float) -> float | None:
        """Wall seconds since the last ground-station heartbeat (None: never seen)."""
        return self._heartbeat.gcs_silence_s(now_s)

    def _queue(self, outs: Sequence[Out], link: int) -> None:
        for out in outs:
            if out.broadcast:
                targets: Sequence[int] = range(len(self._encoders))
            else:
                targets = (link if out.link is None else out.link,)
            for target in targets:
                try:
                    frame = self._encoders[target].pack(out.msg)
                except Exception:  # a field out of its wire range: a bug, never fatal
                    self.stats.encode_errors += 1
                    log.exception("cannot encode %s", out.msg.get_type())
                    continue
                self._out.append((target, frame, None if out.broadcast else out.peer))
                self.stats.sent += 1

    def _apply_key(self) -> None:
        for link_id, encoder in enumerate(self._encoders):
            encoder.set_signing(self.signing.key, link_id, self.signing.now_ticks)

    def _broadcast(self, msgs: Sequence[Message]) -> None:
        self._queue([Out(m, broadcast=True) for m in msgs], 0)

    # ----- receive --------------------------------------------------------

    def _dispatch(self, msg: Message, link: int, peer: Hashable | None, now_s: float) -> bool:
        """Handle one message; False when it was dropped as not from a peer."""
        refused = self.signing.check(msg)
        if refused is not None:
            self._refuse(msg, refused)
            return False
        sender = Sender(link, msg.get_srcSystem(), msg.get_srcComponent(), peer)
        # our own system id from another component is a member of this vehicle (a companion
        # computer, component 191); from component 1 it is our own frame coming back
        if sender.system_id == self.system_id and sender.component_id == 1:
            self.stats.own_echo += 1
            return False
        kind = msg.get_type()
        if kind not in ("PING", "SET_MODE") and hasattr(msg, "target_system"):
            extra = _MISSION_EXTRA_COMPONENTS if kind in _MISSION_TYPES else ()
            broadcast_ok = kind == "COMMAND_LONG" and msg.command in _BROADCAST_COMMANDS
            target_component = getattr(msg, "target_component", 0)
            if not addressed_to_us(self.system_id, msg.target_system, target_component, extra, broadcast_ok):
                self.stats.wrong_target += 1
                return True
        if kind in _REQUESTS:
            # A peer the transport names is one budget whatever ids it claims.
            budget_key = (link, sender.peer) if sender.peer is not None else (link, sender.system_id, sender.component_id)
            if not self._budget.allow(budget_key, now_s):
                self.stats.over_budget += 1
                return True
        if kind == "HEARTBEAT":
            if self.signing.key is None or is_signed(msg):  # unsigned ones never hold off the failsafe
                self._heartbeat.on_heartbeat(msg, sender, now_s)
        elif kind == "SETUP_SIGNING":
            self._on_setup_signing(msg, link)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._queue(self._commands.on_message(msg, sender, now_s), link)
        elif kind in _MISSION_TYPES:
            self._queue(self._mission.on_message(msg, sender, now_s), link)
        elif kind in _PARAM_TYPES:
            self._queue(self._params.on_message(msg, sender, now_s), link)
        elif kind == "FILE_TRANSFER_PROTOCOL":
            self._queue(self._ftp.on_message(msg, sender, now_s), link)
        elif kind == "TIMESYNC":
            self._queue(on_timesync(msg, self.vehicle.snapshot().t_boot_s), link)
        elif kind == "PING":
            self._queue(on_ping(msg, sender), link)
        elif kind == "SET_MODE":
            self._on_set_mode(msg)
        elif kind == "ODOMETRY" and sender.system_id == self.system_id:  # a companion of ours, not anyone
            self._on_odometry(msg, now_s)
        return True

    def _on_odometry(self, msg: Message, now_s: float) -> None:
        pose, why = external_pose(msg)
        if pose is not None:
            self.vehicle.on_odometry(pose, now_s)
            return
        self.stats.odometry_refused += 1
        if self.stats.odometry_refused == 1:
            self._broadcast(self._text.build(mav.MAV_SEVERITY_WARNING, f"Nav: companion ODOMETRY refused: {why}"))

    def _refuse(self, msg: Message, reason: Drop) -> None:
        """Count a frame the signing policy refused; say so once per reason."""
        self.stats.signing_dropped += 1
        if reason in self._reported:
            return
        self._reported.add(reason)
        text = f"Signing: dropped {reason.value} {msg.get_type()} from {msg.get_srcSystem()}/{msg.get_srcComponent()}"
        self._broadcast(self._text.build(mav.MAV_SEVERITY_WARNING, text))

    def _on_setup_signing(self, msg: Message, link: int) -> None:
        change = self.signing.on_setup_signing(msg, self._trusted[link])
        severity = mav.MAV_SEVERITY_NOTICE if change.accepted else mav.MAV_SEVERITY_WARNING
        if change.accepted:
            self._reported.clear()
        # Said under the old key, so the client that asked can still read the answer...
        self._broadcast(self._text.build(severity, change.text))
        if change.accepted:
            self._apply_key()  # ...and everything after under the new one

    def _on_set_mode(self, msg: Message) -> None:
        """SET_MODE (legacy, no ACK): the custom mode packs PX4 main/sub."""
        if msg.target_system != self.system_id:
            self.stats.wrong_target += 1
            return
        if msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            mode = Px4Mode.from_numbers((msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF)
            if mode is not None:
                self.vehicle.set_mode(mode)

    def _one_shot(self, msg_id: int) -> list[Message] | None:
        """Messages for REQUEST_MESSAGE ``msg_id``, None when we cannot send it now."""
        if msg_id == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return [build_autopilot_version()]
        snap = self.vehicle.snapshot()
        if msg_id == MAVLINK_MSG_ID_COMPONENT_METADATA:
            return [build_component_metadata(self._files, int(snap.t_boot_s * 1000))]
        if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT:
            return [build_heartbeat(snap)]
        builder = BUILDERS.get(msg_id)
        if builder is None:
            return None
        built = builder(snap)
        if built is None or built == []:
            return None
        return built if isinstance(built, list) else [built]

    # ----- periodic -------------------------------------------------------

    def tick(self, now_s: float) -> None:
        """Run timers: heartbeat, events, the local origin once set, mission protocol, parameter lists, streams.

        Args:
            now_s: wall clock, s.
        """
        vehicle = self.vehicle
        vehicle.set_gcs_silence(self._heartbeat.gcs_silence_s(now_s))
        snap = vehicle.snapshot()
        for event in vehicle.drain_events():
            if isinstance(event, ItemReached):
                self._queue(self._mission.on_reached(event.seq, now_s), 0)
            elif isinstance(event, StatusMessage):
                self._broadcast(self._text.build(event.severity, event.text))
        if snap.origin_lla is not None and snap.origin_lla != self._origin_said:
            # PX4 announces the local origin on every link when it is set (and again on request)
            self._origin_said = snap.origin_lla
            self._broadcast([gps_global_origin(snap)])
        heartbeat = self._heartbeat.due(snap, now_s)
        if heartbeat is not None:
            self._broadcast([heartbeat])
        self._queue(self._mission.on_tick(snap, now_s), 0)
        self._queue(self._params.on_tick(now_s), 0)
        for link, scheduler in self._schedulers.items():
            for msg_id in scheduler.due(now_s):
                if msg_id == mav.MAVLINK_MSG_ID_HIGHRES_IMU:  # a sensor stream: each message a new sample
                    if self._imu_said.get(link) == snap.sensors.imu_t_s:
                        scheduler.again(msg_id, now_s)
                        continue
                    self._imu_said[link] = snap.sensors.imu_t_s
                try:
                    built = BUILDERS[msg_id](snap)
                except Exception:  # a builder bug costs one message, not the link
                    self.stats.encode_errors += 1
                    log.exception("cannot build message %d", msg_id)
                    continue
                if built is None:
                    continue
                msgs = built if isinstance(built, list) else [built]
                self._queue([Out(m) for m in msgs], link)
