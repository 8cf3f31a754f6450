"""MAVLink FTP client, read-only and sans-IO: list a directory, read a file by burst.

A FILE_TRANSFER_PROTOCOL payload is a 12-byte header (seq, session, opcode, size,
req_opcode, burst_complete, padding, offset) and up to 239 data bytes. Every
request gets a new seq; a request whose reply is lost is resent unchanged (same
seq), which the server answers by repeating its replies, so a retry never moves
a read. A burst's packets are kept only in order: after a gap the rest of the
burst is ignored, and the next burst (asked for when the burst's last packet
arrives, or when nothing useful came for `resend_s`) starts at the first missing
byte. Sizes and entry counts from the
wire are bounded (`MAX_FILE_BYTES`, `MAX_ENTRIES`) before anything is allocated.
"""

from __future__ import annotations

import math
import random
import struct
from dataclasses import dataclass
from typing import Any

from groundnav.link import messages as mav

_HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251
DATA_MAX = PAYLOAD_LEN - _HEADER.size  # 239
#: Largest file a read accepts (the parameter metadata is a few kB).
MAX_FILE_BYTES = 1 << 20
#: Largest directory listing accepted, entries.
MAX_ENTRIES = 4096

# Opcodes and NAK codes of the MAVLink FTP specification (only those a reader uses).
OP_TERMINATE = 1
OP_LIST = 3
OP_OPEN_RO = 4
OP_BURST_READ = 15
OP_ACK = 128
OP_NAK = 129
NAK_EOF = 6
NAK_NAMES = {1: "failed", 2: "failed (errno)", 3: "invalid data size", 4: "invalid session",
             5: "no sessions available", 6: "end of file", 7: "unknown command",
             8: "file exists", 9: "file protected", 10: "file not found"}  # fmt: skip


@dataclass(frozen=True)
class FtpPacket:
    """One decoded FTP payload."""

    seq: int
    session: int
    opcode: int
    req_opcode: int
    burst_complete: bool
    offset: int
    data: bytes


def encode(seq: int, session: int, opcode: int, offset: int = 0, data: bytes = b"", size: int | None = None) -> list[int]:
    """The 251-byte payload of a request (`size` defaults to the data length)."""
    head = _HEADER.pack(seq & 0xFFFF, session, opcode, len(data) if size is None else size, 0, 0, 0, offset)
    raw = head + data
    return list(raw + bytes(PAYLOAD_LEN - len(raw)))


def decode(payload: Any) -> FtpPacket | None:
    """Decode a payload; None when it is short or its size field overruns it."""
    raw = bytes(payload)
    if len(raw) < _HEADER.size:
        return None
    seq, session, opcode, size, req_opcode, burst, _pad, offset = _HEADER.unpack_from(raw)
    if size > DATA_MAX or _HEADER.size + size > len(raw):
        return None
    return FtpPacket(seq, session, opcode, req_opcode, bool(burst), offset, raw[_HEADER.size : _HEADER.size + size])


@dataclass(frozen=True)
class FtpResult:
    """How a transfer ended.

    Attributes:
        ok: the whole file (or listing) arrived.
        data: the file's bytes (empty for a listing or on failure).
        entries: a listing's (kind, name, size) with kind "F" or "D" (empty for a read).
        text: one line for the user.
    """

    ok: bool
    text: str
    data: bytes = b""
    entries: tuple[tuple[str, str, int], ...] = ()


class _FtpTransfer:
    """Shared request/retry machinery: one outstanding request, resent until answered."""

    def __init__(
        self, path: str, target_system: int, target_component: int, resend_s: float, retries: int, seq: int | None
    ) -> None:
        self.path = path
        self.target_system = target_system
        self.target_component = target_component
        self.resend_s = resend_s
        self.retries = retries
        self.result: FtpResult | None = None
        # A random first seq: the server replays its last answer to a repeated (seq, opcode), so a
        # new transfer (or a new groundnav process) must not start where the previous one did.
        self._seq = random.randrange(0x10000) if seq is None else seq & 0xFFFF
        self._request: list[int] = []
        self._req_opcode = 0
        self._tries = 0
        self._next_send_s = math.inf
        self._session: int | None = None

    @property
    def done(self) -> bool:
        """True once finished, successfully or not."""
        return self.result is not None

    @property
    def seq(self) -> int:
        """The last seq sent: a following transfer starts after it."""
        return self._seq

    def _send(self, now_s: float, opcode: int, session: int = 0, offset: int = 0, data: bytes = b"", size: int | None = None) -> list[Any]:
        self._seq = (self._seq + 1) & 0xFFFF
        self._request = encode(self._seq, session, opcode, offset, data, size)
        self._req_opcode = opcode
        self._tries = 0
        self._next_send_s = now_s + self.resend_s
        return [self._message()]

    def _message(self) -> Any:
        return mav.make("FILE_TRANSFER_PROTOCOL", target_network=0, target_system=self.target_system,
                        target_component=self.target_component, payload=self._request)  # fmt: skip

    def _finish(self, ok: bool, text: str, **fields: Any) -> list[Any]:
        self.result = FtpResult(ok, text, **fields)
        self._next_send_s = math.inf
        if self._session is not None and self._req_opcode != OP_TERMINATE:
            session, self._session = self._session, None
            self._seq = (self._seq + 1) & 0xFFFF
            return [mav.make("FILE_TRANSFER_PROTOCOL", target_network=0, target_system=self.target_system,
                             target_component=self.target_component,
                             payload=encode(self._seq, session, OP_TERMINATE))]  # fmt: skip
        return []

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Take a FILE_TRANSFER_PROTOCOL reply from the target."""
        if self.done or msg.get_type() != "FILE_TRANSFER_PROTOCOL" or msg.get_srcSystem() != self.target_system:
            return []
        packet = decode(msg.payload)
        if packet is None or packet.opcode not in (OP_ACK, OP_NAK) or packet.req_opcode != self._req_opcode:
            return []
        if packet.opcode == OP_NAK:
            code = packet.data[0] if packet.data else 0
            return self._on_nak(code, now_s)
        return self._on_ack(packet, now_s)

    def on_tick(self, now_s: float) -> list[Any]:
        """Resend the outstanding request, or give up after `retries` resends."""
        if self.done or now_s < self._next_send_s:
            return []
        if self._tries >= self.retries:
            return self._finish(False, f"FTP {self.path}: no answer after {self.retries} retries")
        self._tries += 1
        self._next_send_s = now_s + self.resend_s
        return self._resend(now_s)

    def _resend(self, now_s: float) -> list[Any]:
        return [self._message()]

    def _on_nak(self, code: int, now_s: float) -> list[Any]:
        return self._finish(False, f"FTP {self.path}: {NAK_NAMES.get(code, f'error {code}')}")

    def _on_ack(self, packet: FtpPacket, now_s: float) -> list[Any]:
        raise NotImplementedError


class FtpRead(_FtpTransfer):
    """Read one file: open read-only, burst-read it whole, terminate the session.

    Args:
        path: absolute path on the vehicle.
        target_system, target_component: the vehicle.
        resend_s: resend an unanswered request (or a stalled burst) after this long, s.
        retries: resends of one request before giving up.
        seq: the seq before the first request (default random).
    """

    def __init__(
        self, path: str, target_system: int, target_component: int = 1, resend_s: float = 0.5, retries: int = 6,
        seq: int | None = None,
    ) -> None:
        super().__init__(path, target_system, target_component, resend_s, retries, seq)
        self._size = 0
        self._buf = bytearray()

    def start(self, now_s: float) -> list[Any]:
        """Send OpenFileRO."""
        return self._send(now_s, OP_OPEN_RO, data=self.path.encode() + b"\x00")

    def _burst(self, now_s: float) -> list[Any]:
        return self._send(now_s, OP_BURST_READ, self._session or 0, len(self._buf), size=DATA_MAX)

    def _resend(self, now_s: float) -> list[Any]:
        if self._req_opcode == OP_BURST_READ:  # a stalled burst restarts at the first missing byte
            tries = self._tries
            out = self._burst(now_s)
            self._tries = tries
            return out
        return [self._message()]

    def _on_ack(self, packet: FtpPacket, now_s: float) -> list[Any]:
        if self._req_opcode == OP_OPEN_RO:
            if len(packet.data) < 4:
                return self._finish(False, f"FTP {self.path}: open answered without a size")
            self._session = packet.session
            self._size = struct.unpack_from("<I", packet.data)[0]
            if self._size > MAX_FILE_BYTES:
                return self._finish(False, f"FTP {self.path}: {self._size} bytes is more than {MAX_FILE_BYTES}")
            if self._size == 0:
                return self._finish(True, f"read {self.path} (0 bytes)", data=b"")
            return self._burst(now_s)
        if packet.session != self._session:
            return []
        if packet.offset == len(self._buf) and packet.data:
            self._buf += packet.data[: self._size - len(self._buf)]
            self._tries = 0
            self._next_send_s = now_s + self.resend_s
        if len(self._buf) >= self._size:
            return self._finish(True, f"read {self.path} ({self._size} bytes)", data=bytes(self._buf))
        if packet.burst_complete:  # the burst is over (with or without gaps): go on from the end
            return self._burst(now_s)
        return []

    def _on_nak(self, code: int, now_s: float) -> list[Any]:
        if code == NAK_EOF and self._req_opcode == OP_BURST_READ:
            if len(self._buf) >= self._size:
                return self._finish(True, f"read {self.path}", data=bytes(self._buf))
            return self._finish(False, f"FTP {self.path}: file ended at {len(self._buf)} of {self._size} bytes")
        return super()._on_nak(code, now_s)


class FtpList(_FtpTransfer):
    """List one directory (ListDirectory from entry 0 until EOF).

    Args: as `FtpRead`.
    """

    def __init__(
        self, path: str, target_system: int, target_component: int = 1, resend_s: float = 0.5, retries: int = 6,
        seq: int | None = None,
    ) -> None:
        super().__init__(path, target_system, target_component, resend_s, retries, seq)
        self._entries: list[tuple[str, str, int]] = []
        self._index = 0  # entries seen, the next request's offset (skipped ones count too)

    def start(self, now_s: float) -> list[Any]:
        """Ask for the first entries."""
        return self._request_more(now_s)

    def _request_more(self, now_s: float) -> list[Any]:
        return self._send(now_s, OP_LIST, offset=self._index, data=self.path.encode() + b"\x00")

    def _on_ack(self, packet: FtpPacket, now_s: float) -> list[Any]:
        if packet.offset != self._index:
            return []
        names = [n for n in packet.data.split(b"\x00") if n]
        if not names:
            return self._finish(True, f"listed {self.path}", entries=tuple(self._entries))
        for raw in names:
            self._index += 1
            text = raw.decode("utf-8", "replace")
            kind, rest = text[:1], text[1:]
            if kind == "F":
                name, _, size = rest.partition("\t")
                self._entries.append(("F", name, int(size) if size.isdigit() else 0))
            elif kind == "D":
                self._entries.append(("D", rest, 0))
        if self._index >= MAX_ENTRIES:
            return self._finish(False, f"FTP {self.path}: more than {MAX_ENTRIES} entries")
        return self._request_more(now_s)

    def _on_nak(self, code: int, now_s: float) -> list[Any]:
        if code == NAK_EOF:
            return self._finish(True, f"listed {self.path}", entries=tuple(self._entries))
        return super()._on_nak(code, now_s)
