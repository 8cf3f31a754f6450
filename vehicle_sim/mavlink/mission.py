"""Mission microservice, vehicle side: upload, download, clear, set current, progress.

Sans-IO: :meth:`MissionService.on_message` and :meth:`on_tick` take the wall
clock and return messages. The vehicle drives retransmission as PX4 does: while
receiving it re-requests the expected item every 250 ms and gives up after 5 s
of silence. An upload is staged and handed to the vehicle only when the last
item arrived and the whole mission validates, so a failed, cancelled or
timed-out upload leaves the old mission flying. Geofence (MAV_MISSION_TYPE_FENCE)
and rally points (RALLY) travel the same way and are stored beside the mission,
each replaced as a whole only when its upload validates (`autopilot.geofence`).

One transfer at a time per mission type, with a named partner (link, transport peer, system and
component id); every request and ACK goes to it alone. A transfer holds the
service once its partner answers (an upload's first item, a download's first
item request) and until it ends or its partner is silent for 5 s: another
client meanwhile gets MAV_MISSION_DENIED and STATUSTEXT "mission transfer in
progress". A transfer that never got an answer (a bare MISSION_COUNT, however
often repeated) holds nothing: the next client takes the service over and the
old partner is told (OPERATION_CANCELLED, same STATUSTEXT). A new MISSION_COUNT
from the partner restarts its upload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from vehicle_sim.autopilot.mission import (
    MAX_MISSION_ITEMS,
    MissionItem,
    MissionResult,
    check_item,
    check_mission,
)
from vehicle_sim.autopilot.feasibility import FlightLimits, check_feasible
from vehicle_sim.autopilot.geofence import MAX_FENCE_ITEMS, MAX_RALLY_ITEMS, check_fence, check_rally
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.routing import Out, Sender, reply
from vehicle_sim.mavlink.statustext import StatusTextService
from vehicle_sim.autopilot.status import MissionState
from vehicle_sim.mavlink.vehicle import Vehicle, VehicleSnapshot
from vehicle_sim.mavlink.wire import Message, mav

RESEND_S = 0.25
TIMEOUT_S = 5.0
CURRENT_PERIOD_S = 1.0
#: MISSION_ITEM_REACHED of the item the vehicle stays on is sent this many times
#: in all, at 1 Hz (PX4: 10), so a lost datagram cannot leave a mission unfinished.
REACHED_REPEATS = 10
NO_MISSION_TOTAL = 65535
BUSY_TEXT = "mission transfer in progress"

_MISSION = mav.MAV_MISSION_TYPE_MISSION
_FENCE = mav.MAV_MISSION_TYPE_FENCE
_RALLY = mav.MAV_MISSION_TYPE_RALLY
_ALL = mav.MAV_MISSION_TYPE_ALL
#: The lists the vehicle stores: mission type -> (largest upload, name in STATUSTEXT).
_TYPES = {_MISSION: (MAX_MISSION_ITEMS, "Mission"), _FENCE: (MAX_FENCE_ITEMS, "Fence"), _RALLY: (MAX_RALLY_ITEMS, "Rally")}
#: Frames whose x/y are degrees in a float MISSION_ITEM (stored as degE7).
_FLOAT_POSITION_FRAMES = frozenset({0, 3, 5, 6, 10, 11})


@dataclass
class _Receiving:
    partner: Sender
    count: int
    mission_type: int
    staging: list[MissionItem] = field(default_factory=list)
    t_last_rx_s: float = 0.0
    t_last_req_s: float = 0.0

    @property
    def next_seq(self) -> int:
        return len(self.staging)

    @property
    def answered(self) -> bool:
        """The partner sent an item since its (last) MISSION_COUNT."""
        return bool(self.staging)


@dataclass
class _Sending:
    partner: Sender
    count: int
    mission_type: int
    t_last_rx_s: float = 0.0
    answered: bool = False  # the partner requested an item


def _same_partner(a: Sender, b: Sender) -> bool:
    return a == b  # link, transport peer and both ids


def _int_or(value: float, default: int) -> int:
    """``round(value)`` for finite values within int32, else ``default``."""
    if not math.isfinite(value) or abs(value) >= 2**31:
        return default
    return int(round(value))


def flight_limits(vehicle: Vehicle) -> FlightLimits | None:
    """The vehicle's distance and altitude limits now; None before it has a home."""
    snap = vehicle.snapshot()
    home = snap.home
    if home is None or not all(math.isfinite(v) for v in (home.lat_deg, home.lon_deg, home.alt_amsl_m)):
        return None
    here = (snap.lat_deg, snap.lon_deg) if snap.position_valid else None
    return FlightLimits.from_params(vehicle.params, (home.lat_deg, home.lon_deg, home.alt_amsl_m), here)


def item_from_message(msg: Message) -> MissionItem:
    """A stored item from MISSION_ITEM_INT, or from legacy MISSION_ITEM (degrees).

    The frame is kept as sent, so a download gives back what was uploaded (a QGC
    plan's frame 3 stays 3; PX4 answers with the ``_INT`` synonym 6, which made a
    downloaded `.plan` differ from the uploaded one).
    """
    if msg.get_type() == "MISSION_ITEM":
        if msg.frame in _FLOAT_POSITION_FRAMES:
            x, y = _int_or(msg.x * 1e7, 2**31 - 1), _int_or(msg.y * 1e7, 2**31 - 1)
        else:
            x, y = _int_or(msg.x, 0), _int_or(msg.y, 0)
    else:
        x, y = msg.x, msg.y
    return MissionItem(
        seq=msg.seq, frame=msg.frame, command=msg.command, current=msg.current,
        autocontinue=msg.autocontinue, param1=msg.param1, param2=msg.param2,
        param3=msg.param3, param4=msg.param4, x=x, y=y, z=msg.z,
        mission_type=msg.mission_type,
    )  # fmt: skip


def item_to_message(item: MissionItem, partner: Sender, current_seq: int, mission_type: int = _MISSION) -> Message:
    """MISSION_ITEM_INT for a download, ``current`` set only on ``current_seq``."""
    return mav.MAVLink_mission_item_int_message(
        partner.system_id, partner.component_id, item.seq,
        item.frame, item.command,
        int(item.seq == current_seq), item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, mission_type,
    )  # fmt: skip


class MissionService:
    """The vehicle end of the mission protocol for one vehicle, over all links.

    Args:
        vehicle: where the committed mission is stored and executed.
        text: shared STATUSTEXT builder.
    """

    def __init__(self, vehicle: Vehicle, text: StatusTextService) -> None:
        self._vehicle = vehicle
        self._text = text
        self._transfers: dict[int, _Receiving | _Sending] = {}  # mission type -> its transfer
        # mission type -> (partner, count) of its last completed upload, to re-ACK a repeated last item.
        self._last_upload: dict[int, tuple[Sender, int]] = {}
        self._current_key: tuple[int, int, int, int] | None = None
        self._t_current_s: float | None = None
        self._reached: tuple[int, int] | None = None  # (seq, sends left)
        self._t_reached_s = 0.0

    # ----- incoming -------------------------------------------------------

    def on_message(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        """Handle one mission-protocol message addressed to us.

        Args:
            msg: MISSION_* message.
            sender: who sent it.
            now_s: wall clock, s.
        """
        kind = msg.get_type()
        handler = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_SET_CURRENT": self._on_set_current,
        }.get(kind)
        return [] if handler is None else handler(msg, sender, now_s)

    def _ack(self, to: Sender, result: int, mission_type: int = _MISSION) -> Out:
        return reply(
            mav.MAVLink_mission_ack_message(to.system_id, to.component_id, result, mission_type), to
        )

    def _statustext(self, severity: int, text: str) -> list[Out]:
        return [Out(m, broadcast=True) for m in self._text.build(severity, text)]

    def _busy(self, to: Sender, result: int, mission_type: int = _MISSION) -> list[Out]:
        """The text first, so a client that stops at the ACK has already seen why."""
        texts = self._text.build(mav.MAV_SEVERITY_WARNING, BUSY_TEXT)
        return [reply(m, to) for m in texts] + [self._ack(to, result, mission_type)]

    def _items(self, mission_type: int) -> tuple[MissionItem, ...]:
        if mission_type == _MISSION:
            return self._vehicle.mission()
        return self._vehicle.plan_items(mission_type)

    def _held_by_other(self, sender: Sender, now_s: float, mission_type: int) -> bool:
        """Another partner's transfer of this type that answered and is not yet timed out."""
        t = self._transfers.get(mission_type)
        return (
            t is not None
            and not _same_partner(t.partner, sender)
            and t.answered
            and now_s - t.t_last_rx_s <= TIMEOUT_S
        )

    def _claim(self, sender: Sender, now_s: float, mission_type: int) -> tuple[bool, list[Out]]:
        """May ``sender`` start a transfer (or clear) of ``mission_type``? With what to send first.

        Returns:
            (False, the refusal to ``sender``) while another partner holds that
            type; else (True, the notice to a partner that is displaced).
        """
        if self._held_by_other(sender, now_s, mission_type):
            return False, self._busy(sender, MissionResult.DENIED, mission_type)
        t = self._transfers.get(mission_type)
        if t is None or _same_partner(t.partner, sender):
            return True, []
        del self._transfers[mission_type]
        return True, self._busy(t.partner, MissionResult.OPERATION_CANCELLED, mission_type)

    def _on_count(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        if msg.mission_type not in _TYPES:
            return [self._ack(sender, MissionResult.UNSUPPORTED, msg.mission_type)]
        may_start, notice = self._claim(sender, now_s, msg.mission_type)
        if not may_start:
            return notice
        return notice + self._start_upload(msg, sender, now_s)

    def _start_upload(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        kind = msg.mission_type
        limit, name = _TYPES[kind]
        self._transfers.pop(kind, None)
        if msg.count > limit:
            return [self._ack(sender, MissionResult.NO_SPACE, kind)] + self._statustext(
                mav.MAV_SEVERITY_WARNING, f"{name} of {msg.count} items > {limit}"
            )
        if msg.count == 0:
            return self._replace((), sender, kind)
        # A new or repeated COUNT from the same partner (re)starts the transfer.
        rx = _Receiving(sender, msg.count, kind, t_last_rx_s=now_s, t_last_req_s=now_s)
        self._transfers[kind] = rx
        self._last_upload.pop(kind, None)
        return [self._request(rx)]

    def _request(self, rx: _Receiving) -> Out:
        return reply(
            mav.MAVLink_mission_request_int_message(
                rx.partner.system_id, rx.partner.component_id, rx.next_seq, rx.mission_type
            ),
            rx.partner,
        )

    def _on_item(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        kind = msg.mission_type
        rx = self._transfers.get(kind)
        if not isinstance(rx, _Receiving) or not _same_partner(rx.partner, sender):
            done = self._last_upload.get(kind)
            if done is not None and _same_partner(done[0], sender) and msg.seq == done[1] - 1:
                return [self._ack(sender, MissionResult.ACCEPTED, kind)]  # our ACK was lost
            if rx is None:
                return [self._ack(sender, MissionResult.ERROR, kind)]
            return [self._ack(sender, MissionResult.DENIED, kind)]  # not its transfer
        name = _TYPES[kind][1]
        if msg.seq >= rx.count:
            del self._transfers[kind]
            return [self._ack(sender, MissionResult.INVALID_SEQUENCE, kind)] + self._statustext(
                mav.MAV_SEVERITY_WARNING, f"{name} item {msg.seq} beyond count {rx.count}"
            )
        if msg.seq != rx.next_seq:
            return []  # duplicate or out of order: the next request repairs it
        item = item_from_message(msg)
        # Fence and rally items are judged as a whole (a polygon spans items) in _replace.
        problem = check_item(item) if kind == _MISSION else None
        if problem is not None:
            del self._transfers[kind]
            return [self._ack(sender, problem.result)] + self._statustext(
                mav.MAV_SEVERITY_WARNING, f"Mission rejected: {problem.reason}"
            )
        rx.staging.append(item)
        rx.t_last_rx_s = now_s
        if rx.next_seq < rx.count:
            rx.t_last_req_s = now_s
            return [self._request(rx)]
        del self._transfers[kind]
        return self._replace(tuple(rx.staging), sender, kind)

    def _replace(self, items: tuple[MissionItem, ...], sender: Sender, kind: int) -> list[Out]:
        """Validate and commit a complete upload (empty = clear) of one type, then ACK it."""
        if kind == _MISSION:
            problem = check_mission(items)
            limits = flight_limits(self._vehicle)
            if problem is None and limits is not None:
                problem = check_feasible(items, limits)
        else:
            problem = (check_fence if kind == _FENCE else check_rally)(items)
        name = _TYPES[kind][1]
        if problem is not None:
            return [self._ack(sender, problem.result, kind)] + self._statustext(
                mav.MAV_SEVERITY_WARNING, f"{name} rejected: {problem.reason}"
            )
        if kind == _MISSION:
            outcome = self._vehicle.replace_mission(items)
        else:
            outcome = self._vehicle.replace_plan_items(kind, items)
        if not outcome.accepted:
            return [self._ack(sender, MissionResult.DENIED, kind)] + self._statustext(
                mav.MAV_SEVERITY_WARNING, f"{name} refused: {outcome.reason}"
            )
        if items:
            self._last_upload[kind] = (sender, len(items))
        else:
            self._last_upload.pop(kind, None)
        if kind == _MISSION:
            self._current_key = None  # force an immediate MISSION_CURRENT
        return [self._ack(sender, MissionResult.ACCEPTED, kind)]

    def _on_request_list(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        kind = msg.mission_type
        if kind not in _TYPES:
            return [reply(mav.MAVLink_mission_count_message(
                sender.system_id, sender.component_id, 0, kind), sender)]  # fmt: skip
        may_start, notice = self._claim(sender, now_s, kind)
        if not may_start:
            return notice
        count = len(self._items(kind))
        if count:
            self._transfers[kind] = _Sending(sender, count, kind, now_s)
        else:
            self._transfers.pop(kind, None)
        return notice + [reply(mav.MAVLink_mission_count_message(
            sender.system_id, sender.component_id, count, kind), sender)]  # fmt: skip

    def _on_request(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        kind = msg.mission_type
        if kind not in _TYPES:
            return [self._ack(sender, MissionResult.UNSUPPORTED, kind)]
        if self._held_by_other(sender, now_s, kind):
            return self._busy(sender, MissionResult.DENIED, kind)
        items = self._items(kind)
        tx = self._transfers.get(kind)
        if msg.seq >= len(items):
            if tx is not None and _same_partner(tx.partner, sender):
                del self._transfers[kind]
            return [self._ack(sender, MissionResult.INVALID_SEQUENCE, kind)]
        if isinstance(tx, _Sending) and _same_partner(tx.partner, sender):
            tx.t_last_rx_s = now_s
            tx.answered = True
        current = self._vehicle.snapshot().mission_seq if kind == _MISSION else -1
        return [reply(item_to_message(items[msg.seq], sender, current, kind), sender)]

    def _on_ack(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        # Ends a download (ACCEPTED) or cancels an upload (any code) from the partner.
        t = self._transfers.get(msg.mission_type)
        if t is not None and _same_partner(t.partner, sender):
            del self._transfers[msg.mission_type]
        return []

    def _on_clear(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        kind = msg.mission_type
        if kind != _ALL and kind not in _TYPES:
            return [self._ack(sender, MissionResult.UNSUPPORTED, kind)]
        kinds = tuple(_TYPES) if kind == _ALL else (kind,)
        for k in kinds:  # all or nothing: refuse if another partner holds any of them
            if self._held_by_other(sender, now_s, k):
                return self._busy(sender, MissionResult.DENIED, kind)
        notice: list[Out] = []
        accepted = True
        for k in kinds:
            notice += self._claim(sender, now_s, k)[1]
            self._transfers.pop(k, None)
            self._last_upload.pop(k, None)
            if k == _MISSION:
                outcome = self._vehicle.replace_mission(())
                self._current_key = None
            else:
                outcome = self._vehicle.replace_plan_items(k, ())
            accepted = accepted and outcome.accepted
        result = MissionResult.ACCEPTED if accepted else MissionResult.DENIED
        return notice + [self._ack(sender, result, kind)]

    def _on_set_current(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        return self.set_current(msg.seq, now_s)

    def set_current(self, seq: int, now_s: float) -> list[Out]:
        """Make ``seq`` current (MISSION_SET_CURRENT or DO_SET_MISSION_CURRENT).

        Returns:
            MISSION_CURRENT at once on success, else a STATUSTEXT saying why.
        """
        if not 0 <= seq < len(self._vehicle.mission()):
            return self._statustext(mav.MAV_SEVERITY_WARNING, "WP CURR CMD: Not in list")
        outcome = self._vehicle.set_mission_current(seq)
        if not outcome.accepted:
            return self._statustext(mav.MAV_SEVERITY_WARNING, outcome.reason or "WP CURR CMD: refused")
        return [self._current(self._vehicle.snapshot(), now_s)]

    # ----- periodic -------------------------------------------------------

    def on_reached(self, seq: int, now_s: float) -> list[Out]:
        """A NAV item was reached: MISSION_ITEM_REACHED now, repeated at 1 Hz."""
        self._reached = (seq, REACHED_REPEATS - 1)
        self._t_reached_s = now_s
        return [Out(mav.MAVLink_mission_item_reached_message(seq), broadcast=True)]

    def _current_fields(self, snap: VehicleSnapshot) -> tuple[int, int, int, int]:
        """MISSION_CURRENT (seq, total, mission_state, mission_mode)."""
        total = len(self._vehicle.mission())
        state = snap.mission_state if total else MissionState.NO_MISSION
        mode = 1 if snap.mode is Px4Mode.AUTO_MISSION else (2 if total else 0)
        seq = min(max(snap.mission_seq, 0), 65535)
        return seq, total if total else NO_MISSION_TOTAL, int(state), mode

    def _current(self, snap: VehicleSnapshot, now_s: float) -> Out:
        self._current_key = self._current_fields(snap)
        self._t_current_s = now_s
        return Out(mav.MAVLink_mission_current_message(*self._current_key), broadcast=True)

    def on_tick(self, snap: VehicleSnapshot, now_s: float) -> list[Out]:
        """Resends, timeouts, MISSION_CURRENT (1 Hz and on change), reached repeats."""
        out: list[Out] = []
        for kind, t in list(self._transfers.items()):
            if isinstance(t, _Receiving):
                if now_s - t.t_last_rx_s > TIMEOUT_S:
                    del self._transfers[kind]
                    out.append(self._ack(t.partner, MissionResult.OPERATION_CANCELLED, kind))
                    out.extend(self._statustext(mav.MAV_SEVERITY_WARNING, f"{_TYPES[kind][1]} upload timeout"))
                elif now_s - t.t_last_req_s >= RESEND_S:
                    t.t_last_req_s = now_s
                    out.append(self._request(t))
            elif now_s - t.t_last_rx_s > TIMEOUT_S:
                del self._transfers[kind]
        if (
            self._current_fields(snap) != self._current_key
            or self._t_current_s is None
            or now_s - self._t_current_s >= CURRENT_PERIOD_S
        ):
            out.append(self._current(snap, now_s))
        if self._reached is not None and now_s - self._t_reached_s >= 1.0:
            seq, left = self._reached
            # Repeat only while the vehicle stays on that item (mission complete or
            # holding there): once it moved on, MAVSDK would read an old REACHED as
            # progress going backwards.
            if seq != snap.mission_seq:
                self._reached = None
            else:
                self._t_reached_s = now_s
                out.append(Out(mav.MAVLink_mission_item_reached_message(seq), broadcast=True))
                self._reached = (seq, left - 1) if left > 1 else None
        return out
