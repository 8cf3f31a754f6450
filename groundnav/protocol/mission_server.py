"""The vehicle side of the mission protocol, PX4-shaped and sans-IO.

groundnav uses it as a stand-in vehicle: the mission benchmark and the transfer tests
run the ground-station state machines against it over lossy or loopback links without
a simulator. It follows docs/mavlink-interface.md ("Mission and parameter services"): the vehicle owns
retransmission (re-requests every `rerequest_s`), an upload is committed only when the
last item arrives, a duplicate last item is answered with the ACK again, and a partner
that goes silent for `idle_timeout_s` is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from groundnav.model.mission import MissionItem, MissionType
from groundnav.protocol.mission import NO_MISSION_TOTAL, decode_item, encode_item


@dataclass
class _Receiving:
    partner: tuple[int, int]
    mission_type: int
    count: int
    staging: list[MissionItem]
    t_request_s: float
    t_valid_s: float


@dataclass
class _Sending:
    partner: tuple[int, int]
    mission_type: int
    t_valid_s: float


class MissionServer:
    """Answers mission uploads, downloads, clears and set-current requests.

    Args:
        capacity: Most items per list; a larger MISSION_COUNT gets NO_SPACE.
        rerequest_s: Re-request period for a missing upload item, s.
        idle_timeout_s: Drop a transfer after this long without a valid message, s.
    """

    def __init__(
        self, capacity: int = 1000, rerequest_s: float = 0.25, idle_timeout_s: float = 5.0
    ) -> None:
        self.capacity = capacity
        self.rerequest_s = rerequest_s
        self.idle_timeout_s = idle_timeout_s
        self.lists: dict[int, tuple[MissionItem, ...]] = {
            MissionType.MISSION: (),
            MissionType.FENCE: (),
            MissionType.RALLY: (),
        }
        self.current_seq = 0
        self._state: _Receiving | _Sending | None = None
        self._last_commit: tuple[tuple[int, int], int, int] | None = None

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Feed one message from a ground station.

        Args:
            msg: A pymavlink message (its header names the sender).
            now_s: Current time, s.

        Returns:
            Messages to send back to that sender.
        """
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        handler = getattr(self, f"_on_{msg.get_type().lower()}", None)
        return handler(msg, partner, now_s) if handler is not None else []

    def on_tick(self, now_s: float) -> list[Any]:
        """Advance time: re-request a missing item, drop a silent partner.

        Args:
            now_s: Current time, s.

        Returns:
            Messages to send to the current partner.
        """
        state = self._state
        if state is None:
            return []
        if now_s - state.t_valid_s >= self.idle_timeout_s:
            self._state = None
            return []
        if isinstance(state, _Receiving) and now_s - state.t_request_s >= self.rerequest_s:
            state.t_request_s = now_s
            return [self._request(state, len(state.staging))]
        return []

    def _busy_with_other(self, partner: tuple[int, int]) -> bool:
        return self._state is not None and self._state.partner != partner

    def _on_mission_count(self, msg: Any, partner: tuple[int, int], now_s: float) -> list[Any]:
        if self._busy_with_other(partner):
            return [self._ack(partner, mavlink.MAV_MISSION_ERROR, msg.mission_type)]
        state = self._state
        if isinstance(state, _Receiving) and state.count == msg.count and not state.staging:
            state.t_valid_s = now_s
            return [self._request(state, 0)]  # our first request was lost
        if msg.count > self.capacity:
            self._state = None
            return [self._ack(partner, mavlink.MAV_MISSION_NO_SPACE, msg.mission_type)]
        if msg.count == 0:
            self._state = None
            self._commit(msg.mission_type, ())
            return [self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)]
        self._state = _Receiving(partner, msg.mission_type, msg.count, [], now_s, now_s)
        return [self._request(self._state, 0)]

    def _on_mission_item_int(self, msg: Any, partner: tuple[int, int], now_s: float) -> list[Any]:
        state = self._state
        if not isinstance(state, _Receiving) or state.partner != partner:
            if self._last_commit == (partner, msg.mission_type, msg.seq):
                return [self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)]
            return []
        if msg.mission_type != state.mission_type or msg.seq != len(state.staging):
            return []
        state.staging.append(decode_item(msg))
        state.t_valid_s = now_s
        if len(state.staging) < state.count:
            state.t_request_s = now_s
            return [self._request(state, len(state.staging))]
        self._state = None
        self._commit(state.mission_type, tuple(state.staging))
        self._last_commit = (partner, state.mission_type, state.count - 1)
        return [self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, state.mission_type)]

    def _on_mission_request_list(
        self, msg: Any, partner: tuple[int, int], now_s: float
    ) -> list[Any]:
        if self._busy_with_other(partner):
            return [self._ack(partner, mavlink.MAV_MISSION_ERROR, msg.mission_type)]
        items = self.lists.get(msg.mission_type)
        if items is None:
            return [self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type)]
        self._state = _Sending(partner, msg.mission_type, now_s) if items else None
        return [
            mavlink.MAVLink_mission_count_message(
                partner[0], partner[1], len(items), msg.mission_type
            )
        ]

    def _on_mission_request_int(
        self, msg: Any, partner: tuple[int, int], now_s: float
    ) -> list[Any]:
        state = self._state
        if not isinstance(state, _Sending) or state.partner != partner:
            return []
        items = self.lists[state.mission_type]
        if msg.seq >= len(items):
            self._state = None
            return [self._ack(partner, mavlink.MAV_MISSION_ERROR, state.mission_type)]
        state.t_valid_s = now_s
        item = items[msg.seq]
        is_current = state.mission_type == MissionType.MISSION and msg.seq == self.current_seq
        out = encode_item(item, msg.seq, partner[0], partner[1], state.mission_type)
        out.current = int(is_current)
        return [out]

    # A legacy MISSION_REQUEST is answered with MISSION_ITEM_INT (devguide).
    _on_mission_request = _on_mission_request_int

    def _on_mission_ack(self, msg: Any, partner: tuple[int, int], now_s: float) -> list[Any]:
        if self._state is not None and self._state.partner == partner:
            self._state = None
        return []

    def _on_mission_clear_all(self, msg: Any, partner: tuple[int, int], now_s: float) -> list[Any]:
        if self._busy_with_other(partner):
            return [self._ack(partner, mavlink.MAV_MISSION_ERROR, msg.mission_type)]
        types = list(self.lists) if msg.mission_type == MissionType.ALL else [msg.mission_type]
        for mission_type in types:
            self._commit(mission_type, ())
        return [self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)]

    def _on_mission_set_current(
        self, msg: Any, partner: tuple[int, int], now_s: float
    ) -> list[Any]:
        if msg.seq < len(self.lists[MissionType.MISSION]):
            self.current_seq = msg.seq
        return [self.mission_current()]

    def mission_current(self) -> Any:
        """The MISSION_CURRENT the vehicle broadcasts (1 Hz and on every change)."""
        total = len(self.lists[MissionType.MISSION]) or NO_MISSION_TOTAL
        return mavlink.MAVLink_mission_current_message(self.current_seq, total)

    def _commit(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        self.lists[mission_type] = items
        if mission_type == MissionType.MISSION:
            flagged = [i for i, item in enumerate(items) if item.current]
            self.current_seq = flagged[0] if flagged else 0

    def _request(self, state: _Receiving, seq: int) -> Any:
        return mavlink.MAVLink_mission_request_int_message(
            state.partner[0], state.partner[1], seq, state.mission_type
        )

    def _ack(self, partner: tuple[int, int], result: int, mission_type: int) -> Any:
        return mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result, mission_type)
