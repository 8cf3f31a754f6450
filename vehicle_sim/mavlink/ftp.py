"""MAVLink FTP, read-only: list, open, read, burst read, terminate (docs/mavlink-interface.md, "FTP").

A FILE_TRANSFER_PROTOCOL payload is a 12-byte header (seq, session, opcode,
size, req_opcode, burst_complete, padding, offset) and up to 239 data bytes.
Each reply carries the request's seq plus one (a burst advances it per packet);
a request that repeats the last one of its peer (same seq and opcode) gets the
same replies again, so a client retrying after a lost reply never moves a read.

The tree is an in-memory mapping of absolute paths to bytes, built by the
vehicle: nothing a peer sends ever names a host path. Writing opcodes are
refused (FileProtected); sessions are few and owned by the peer that opened
them; a burst sends a bounded number of packets per request.
"""

from __future__ import annotations

import posixpath
import struct
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum

from vehicle_sim.mavlink.routing import Out, Sender, reply
from vehicle_sim.mavlink.wire import Message, mav

HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251
DATA_MAX = PAYLOAD_LEN - HEADER.size  # 239


class Op(IntEnum):
    """FTP opcodes (MAVLink FTP specification)."""

    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Nak(IntEnum):
    """NAK error codes (the first data byte of a NAK)."""

    FAIL = 1
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


_WRITING = frozenset(
    {
        Op.CREATE_FILE, Op.WRITE_FILE, Op.REMOVE_FILE, Op.CREATE_DIRECTORY,
        Op.REMOVE_DIRECTORY, Op.OPEN_FILE_WO, Op.TRUNCATE_FILE, Op.RENAME,
    }
)  # fmt: skip


@dataclass(frozen=True, slots=True)
class Packet:
    """One FTP payload, decoded.

    Attributes:
        seq: sequence number. session: session id. opcode: `Op` (or unknown int).
        req_opcode: the request a reply answers. burst_complete: last packet of a burst.
        offset: file offset or directory entry index. data: at most 239 bytes.
    """

    seq: int
    session: int
    opcode: int
    req_opcode: int = 0
    burst_complete: bool = False
    offset: int = 0
    data: bytes = b""

    @property
    def size(self) -> int:
        """The header's size field: the data length (in a read request, the bytes asked for)."""
        return len(self.data)

    def to_payload(self) -> list[int]:
        """The 251-byte payload (zero padded) of this packet."""
        head = HEADER.pack(
            self.seq & 0xFFFF, self.session, self.opcode, len(self.data),
            self.req_opcode, int(self.burst_complete), 0, self.offset,
        )  # fmt: skip
        raw = head + self.data
        return list(raw + bytes(PAYLOAD_LEN - len(raw)))


def parse_payload(payload: bytes | list[int]) -> Packet | None:
    """Decode a payload; None when its header claims more data than it can carry."""
    raw = bytes(payload)
    if len(raw) < HEADER.size:
        return None
    seq, session, opcode, size, req_opcode, burst, _pad, offset = HEADER.unpack_from(raw)
    if size > DATA_MAX or HEADER.size + size > len(raw):
        return None
    return Packet(seq, session, opcode, req_opcode, bool(burst), offset, raw[HEADER.size : HEADER.size + size])


def canonical_path(data: bytes) -> str:
    """An absolute, normalised path from a request's data (NUL-terminated or not)."""
    text = data.split(b"\x00", 1)[0].decode("ascii", errors="replace").strip()
    return posixpath.normpath("/" + text.lstrip("/")).replace("//", "/")


@dataclass(frozen=True, slots=True)
class _Session:
    owner: tuple[int, int, int]
    path: str


class FtpService:
    """The vehicle's read-only file server.

    Args:
        files: absolute path -> contents; directories are implied by the paths.
        max_sessions: open files at once, over all peers.
        burst_packets: packets sent for one BurstReadFile request.
        max_peers: peers whose last reply is kept for retransmission.
    """

    def __init__(
        self, files: Mapping[str, bytes], max_sessions: int = 4, burst_packets: int = 16, max_peers: int = 16
    ) -> None:
        self._files = {posixpath.normpath(p): bytes(b) for p, b in files.items()}
        self._dirs = self._directories(self._files)
        self._sessions: dict[int, _Session] = {}
        self._max_sessions = max_sessions
        self._burst_packets = burst_packets
        self._max_peers = max_peers
        self._last: OrderedDict[tuple[int, int, int], tuple[int, int, list[Out]]] = OrderedDict()
        #: Requests refused or undecodable (EOF, the normal end of a read, is not counted).
        self.refused = 0

    @staticmethod
    def _directories(files: Mapping[str, bytes]) -> dict[str, list[str]]:
        """Directory -> sorted entries (``F<name>\\t<size>`` / ``D<name>``)."""
        children: dict[str, set[str]] = {"/": set()}
        for path, content in files.items():
            parent, name = posixpath.split(path)
            children.setdefault(parent, set()).add(f"F{name}\t{len(content)}")
            while parent != "/":
                grand, dname = posixpath.split(parent)
                children.setdefault(grand, set()).add(f"D{dname}")
                children.setdefault(parent, set())
                parent = grand
        return {d: sorted(entries) for d, entries in children.items()}

    def on_message(self, msg: Message, sender: Sender, now_s: float) -> list[Out]:
        """Answer one FILE_TRANSFER_PROTOCOL request."""
        del now_s  # FTP has no vehicle-side timers: the client retries
        req = parse_payload(msg.payload)
        if req is None:
            self.refused += 1
            return []
        peer = (sender.link, sender.system_id, sender.component_id)
        last = self._last.get(peer)
        if last is not None and last[0] == req.seq and last[1] == req.opcode:
            return last[2]
        replies = [self._out(sender, p) for p in self._answer(req, peer)]
        self._last[peer] = (req.seq, req.opcode, replies)
        self._last.move_to_end(peer)
        while len(self._last) > self._max_peers:
            self._last.popitem(last=False)
        return replies

    @staticmethod
    def _out(sender: Sender, packet: Packet) -> Out:
        msg = mav.MAVLink_file_transfer_protocol_message(
            0, sender.system_id, sender.component_id, packet.to_payload()
        )
        return reply(msg, sender)

    def _answer(self, req: Packet, peer: tuple[int, int, int]) -> list[Packet]:
        op = req.opcode
        if op == Op.LIST_DIRECTORY:
            return [self._list(req)]
        if op == Op.OPEN_FILE_RO:
            return [self._open(req, peer)]
        if op in (Op.READ_FILE, Op.BURST_READ_FILE):
            session = self._sessions.get(req.session)
            if session is None or session.owner != peer:
                return [self._nak(req, Nak.INVALID_SESSION)]
            content = self._files[session.path]
            if op == Op.READ_FILE:
                return [self._read(req, content)]
            return self._burst(req, content)
        if op == Op.TERMINATE_SESSION:
            session = self._sessions.get(req.session)
            if session is None or session.owner != peer:
                return [self._nak(req, Nak.INVALID_SESSION)]
            del self._sessions[req.session]
            return [self._ack(req)]
        if op == Op.RESET_SESSIONS:
            for sid in [s for s, session in self._sessions.items() if session.owner == peer]:
                del self._sessions[sid]
            return [self._ack(req)]
        if op in _WRITING:
            return [self._nak(req, Nak.FILE_PROTECTED)]
        return [self._nak(req, Nak.UNKNOWN_COMMAND)]

    def _list(self, req: Packet) -> Packet:
        entries = self._dirs.get(canonical_path(req.data))
        if entries is None:
            return self._nak(req, Nak.FILE_NOT_FOUND)
        if req.offset >= len(entries):
            return self._nak(req, Nak.EOF)
        data = b""
        for entry in entries[req.offset :]:
            encoded = entry.encode("ascii", errors="replace") + b"\x00"
            if len(data) + len(encoded) > DATA_MAX:
                break
            data += encoded
        return self._ack(req, data)

    def _open(self, req: Packet, peer: tuple[int, int, int]) -> Packet:
        path = canonical_path(req.data)
        if path not in self._files:
            return self._nak(req, Nak.FILE_NOT_FOUND)
        free = [s for s in range(self._max_sessions) if s not in self._sessions]
        if not free:
            return self._nak(req, Nak.NO_SESSIONS_AVAILABLE)
        self._sessions[free[0]] = _Session(peer, path)
        size = struct.pack("<I", len(self._files[path]))
        return Packet(req.seq + 1, free[0], Op.ACK, req.opcode, False, 0, size)

    def _read(self, req: Packet, content: bytes) -> Packet:
        if req.offset >= len(content):
            return self._nak(req, Nak.EOF)
        size = min(req.size, DATA_MAX) or DATA_MAX
        return self._ack(req, content[req.offset : req.offset + size])

    def _burst(self, req: Packet, content: bytes) -> list[Packet]:
        if req.offset >= len(content):
            return [self._nak(req, Nak.EOF)]
        chunk = min(req.size, DATA_MAX) or DATA_MAX
        packets = []
        offset = req.offset
        for k in range(self._burst_packets):
            data = content[offset : offset + chunk]
            last = k == self._burst_packets - 1 or offset + len(data) >= len(content)
            packets.append(Packet(req.seq + 1 + k, req.session, Op.ACK, req.opcode, last, offset, data))
            offset += len(data)
            if last:
                break
        return packets

    @staticmethod
    def _ack(req: Packet, data: bytes = b"") -> Packet:
        return Packet(req.seq + 1, req.session, Op.ACK, req.opcode, False, req.offset, data)

    def _nak(self, req: Packet, code: Nak) -> Packet:
        if code != Nak.EOF:
            self.refused += 1
        return Packet(req.seq + 1, req.session, Op.NAK, req.opcode, False, req.offset, bytes([code]))
