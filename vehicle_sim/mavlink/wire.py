"""MAVLink 2 framing for the vehicle: the only vehicle_sim module that frames with pymavlink.

(``nav/health.py`` reads the ESTIMATOR_STATUS_FLAGS values from the same dialect module,
the estimator's verdict being defined in those bits; it frames nothing.)

The dialect module is chosen here explicitly (``pymavlink.dialects.v20.common``,
with the project's additions such as COMPONENT_METADATA registered by ``mavlink_dialect``),
so frames are always MAVLink 2 whatever ``MAVLINK20`` says; no ``mavutil`` (its
dialect and wire version are picked by an environment variable at import).
Everything else in ``vehicle_sim.mavlink`` reaches pymavlink's message classes
and enums through :data:`mav`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mavlink_dialect import MAVLINK_MSG_ID_COMPONENT_METADATA, MAVLink_component_metadata_message
from mavlink_dialect import common as mav

__all__ = [
    "mav", "Message", "Encoder", "Decoder", "DecodeStats",
    "MAVLINK_MSG_ID_COMPONENT_METADATA", "MAVLink_component_metadata_message",
]  # fmt: skip

#: A decoded MAVLink message (pymavlink's generated class).
Message = mav.MAVLink_message


class Encoder:
    """Packs messages as MAVLink 2 frames from one system/component.

    Each link owns one encoder so each has its own packet sequence, as PX4's
    MAVLink instances do.
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        """Args:
        system_id: our MAVLink system id (1 for the vehicle).
        component_id: our component id (1, MAV_COMP_ID_AUTOPILOT1).
        """
        self._mav = mav.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._now_ticks: Callable[[], int] = lambda: 0

    def set_signing(self, key: bytes | None, link_id: int, now_ticks: Callable[[], int]) -> None:
        """Sign every frame from now on with ``key`` (None: stop signing).

        Args:
            key: 32-byte secret.
            link_id: the signature's link id (one per link, so each link's
                timestamps rise on their own).
            now_ticks: the wall clock as a signing timestamp; each frame carries
                the later of it and the previous frame's + 1.
        """
        signing = self._mav.signing
        signing.secret_key = key
        signing.sign_outgoing = key is not None
        signing.link_id = link_id
        self._now_ticks = now_ticks

    def pack(self, msg: Message) -> bytes:
        """The wire bytes of ``msg`` (advances this link's sequence number)."""
        signing = self._mav.signing
        if signing.sign_outgoing:
            signing.timestamp = max(signing.timestamp, self._now_ticks())
        return bytes(msg.pack(self._mav))


@dataclass
class DecodeStats:
    """What the decoder threw away, for the status line and the tests.

    Attributes:
        frames_ok: messages decoded.
        frames_bad: bytes runs or frames dropped (bad CRC, unknown id, truncated).
    """

    frames_ok: int = 0
    frames_bad: int = 0


class Decoder:
    """Turns received bytes into messages; never raises on hostile input.

    Datagram links call :meth:`decode_datagram` (a frame never spans UDP
    datagrams, so each starts from a clean parser and a truncated frame cannot
    swallow the next datagram); stream links call :meth:`decode_stream`.
    """

    def __init__(self) -> None:
        self.stats = DecodeStats()
        self._stream = self._new_parser()

    @staticmethod
    def _new_parser() -> mav.MAVLink:
        parser = mav.MAVLink(None, srcSystem=0, srcComponent=0)
        parser.robust_parsing = True
        return parser

    def decode_datagram(self, data: bytes) -> list[Message]:
        """Messages in one UDP datagram; garbage is counted and dropped."""
        return self._parse(self._new_parser(), data)[0]

    def decode_stream(self, data: bytes) -> list[Message]:
        """Messages completed by ``data`` on a byte-stream link (TCP)."""
        out, broken = self._parse(self._stream, data)
        if broken:
            self._stream = self._new_parser()
        return out

    def _parse(self, parser: mav.MAVLink, data: bytes) -> tuple[list[Message], bool]:
        """(good messages, whether the parser raised and must be replaced)."""
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed frames despite robust_parsing
            self.stats.frames_bad += 1
            return [], True
        good = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.stats.frames_bad += 1
            else:
                good.append(msg)
        self.stats.frames_ok += len(good)
        return good, False
