"""STATUSTEXT: operator text, split into 50-character chunks for long messages."""

from __future__ import annotations

from vehicle_sim.mavlink.wire import Message, mav

CHUNK_CHARS = 50


class StatusTextService:
    """Builds STATUSTEXT messages; long texts get an id and chunk sequence."""

    def __init__(self) -> None:
        self._next_id = 1

    def build(self, severity: int, text: str) -> list[Message]:
        """STATUSTEXT message(s) for one text.

        Args:
            severity: MAV_SEVERITY 0-7.
            text: any length; non-ASCII characters are replaced by '?'.

        Returns:
            One message for up to 50 characters, else chunks sharing an id, the
            last one shorter than 50 (an empty one when the length divides).
        """
        data = text.encode("ascii", "replace")
        if len(data) <= CHUNK_CHARS:
            return [mav.MAVLink_statustext_message(severity, data, 0, 0)]
        text_id = self._next_id
        self._next_id = self._next_id % 65535 + 1
        chunks = [data[i : i + CHUNK_CHARS] for i in range(0, len(data), CHUNK_CHARS)]
        if len(chunks[-1]) == CHUNK_CHARS:
            chunks.append(b"")
        return [
            mav.MAVLink_statustext_message(severity, chunk, text_id, seq)
            for seq, chunk in enumerate(chunks)
        ]
