"""MAVLink 2 signing, the ground station's side: the key file, what we accept, whether we may send.

Sans-IO with an injected wall clock (signing timestamps count 10 us since
2015-01-01 UTC). The key is SHA-256 of a passphrase, the first line of a file
only its owner can read, as MAVProxy's ``signing setup`` derives it, so one
passphrase works in MAVProxy, groundnav and ``vehicle-sim``.

With a key, a signed frame must carry our key's signature and a timestamp
newer than the last of its (link id, system, component) stream and at most a
minute ahead of our clock (a stream's timestamp is recorded only once its
signature checks, so a forged frame cannot stall the vehicle's telemetry);
unsigned frames are accepted as HEARTBEAT or RADIO_STATUS, and otherwise only
from a system that has never signed (a vehicle without a key yet). Without a
key nothing can be checked, and once a vehicle is seen signing we must not
send to it at all (:attr:`LinkSigning.may_send`).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groundnav.link import messages as mav

_SIGNED_FLAG = 0x01  # MAVLINK_IFLAG_SIGNED
_EPOCH_UNIX_S = 1_420_070_400
_TICKS_PER_S = 100_000
_MAX_AHEAD_TICKS = 60 * _TICKS_PER_S
_UNSIGNED_OK = frozenset({mav.const("MAVLINK_MSG_ID_HEARTBEAT"), mav.const("MAVLINK_MSG_ID_RADIO_STATUS")})

#: What the status line shows for a vehicle.
SIGNED, UNSIGNED, SIGNED_NO_KEY = "signed", "UNSIGNED", "signed: no key"


class SigningKeyError(ValueError):
    """The key file cannot be used; the message names the file and the fix."""


def passphrase_key(passphrase: str) -> bytes:
    """SHA-256 of the passphrase's UTF-8 bytes: MAVProxy's ``signing setup`` key."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def load_key(path: str | Path) -> bytes:
    """The 32-byte key from a passphrase file (its first line, line ending removed).

    Raises:
        SigningKeyError: missing, not a file, readable by group or others, empty, not UTF-8.
    """
    path = Path(path).expanduser()
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not hang us
        try:
            info = os.fstat(fd)  # the file we read is the file we checked
            if not stat.S_ISREG(info.st_mode):
                raise SigningKeyError(f"signing key {path}: not a regular file")
            if info.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
                raise SigningKeyError(
                    f"signing key {path}: permissions {stat.S_IMODE(info.st_mode):o} let others read it; "
                    f"chmod 600 {path}"
                )
            line = os.read(fd, 4096).split(b"\n", 1)[0].removesuffix(b"\r")
        finally:
            os.close(fd)
    except OSError as exc:
        raise SigningKeyError(f"signing key {path}: {exc.strerror}") from None
    try:
        passphrase = line.decode("utf-8")
    except UnicodeDecodeError:
        raise SigningKeyError(f"signing key {path}: the passphrase line is not UTF-8") from None
    if not passphrase:
        raise SigningKeyError(f"signing key {path}: the first line (the passphrase) is empty")
    return passphrase_key(passphrase)


def frame_signed(msg: Any) -> bool:
    """The frame carried a signature block (verified or not)."""
    return bool(msg.get_header().incompat_flags & _SIGNED_FLAG)


class LinkSigning:
    """Per-link signing state: our key, the streams' last timestamps, who signs.

    Args:
        key: 32-byte key, None without one.
        wall_clock: Unix time, s.
    """

    def __init__(self, key: bytes | None, wall_clock: Callable[[], float]) -> None:
        self._wall_clock = wall_clock
        self._key = key
        self._streams: dict[tuple[int, int, int], int] = {}
        self._signers: set[int] = set()
        self.rejected = 0
        """Frames dropped: wrongly signed, replayed, too far ahead, or unsigned from a signer."""

    @property
    def key(self) -> bytes | None:
        """Our key (None: we cannot sign)."""
        return self._key

    def set_key(self, key: bytes | None) -> None:
        """Switch keys (after a SETUP_SIGNING we sent); streams start afresh."""
        self._key = key
        self._streams.clear()

    def now_ticks(self) -> int:
        """The wall clock as a signing timestamp."""
        return max(0, int((self._wall_clock() - _EPOCH_UNIX_S) * _TICKS_PER_S))

    @property
    def may_send(self) -> bool:
        """False when a vehicle here signs and we have no key: we never send it unsigned frames."""
        return self._key is not None or not self._signers

    def signs(self, sysid: int) -> bool:
        """System ``sysid`` has sent signed frames."""
        return sysid in self._signers

    def accept(self, msg: Any) -> bool:
        """Whether to let ``msg`` in; a verified one is marked (``msg.get_signed()`` is True)."""
        sysid = msg.get_srcSystem()
        if not frame_signed(msg):
            ok = self._key is None or msg.get_msgId() in _UNSIGNED_OK or sysid not in self._signers
        else:
            self._signers.add(sysid)
            ok = self._key is None or self._verify(msg)
        if not ok:
            self.rejected += 1
        return ok

    def _verify(self, msg: Any) -> bool:
        frame = bytes(msg.get_msgbuf())
        signature, body = frame[-6:], frame[:-6]
        if not hmac.compare_digest(hashlib.sha256(self._key + body).digest()[:6], signature):  # type: ignore[operator]
            return False
        link_id, stamp = frame[-13], int.from_bytes(frame[-12:-6], "little")
        header = msg.get_header()
        stream = (link_id, header.srcSystem, header.srcComponent)
        if stamp <= self._streams.get(stream, -1) or stamp > self.now_ticks() + _MAX_AHEAD_TICKS:
            return False
        self._streams[stream] = stamp
        msg._signed = True  # pymavlink's own flag, so get_signed() tells the rest of groundnav
        msg._link_id = link_id
        return True


def signing_state(heartbeat: Any | None) -> str:
    """``"signed"``, ``"UNSIGNED"`` or ``"signed: no key"`` from a vehicle's latest HEARTBEAT."""
    if heartbeat is None or not frame_signed(heartbeat):
        return UNSIGNED
    return SIGNED if heartbeat.get_signed() else SIGNED_NO_KEY
