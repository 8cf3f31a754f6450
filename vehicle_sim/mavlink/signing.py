"""MAVLink 2 message signing, the vehicle's policy: which frames get in, and the key's life.

Sans-IO: the wall clock is injected (signing timestamps count 10 us units
since 2015-01-01 UTC) and the key store is a callback. pymavlink parses a
signed frame without checking it (our decoders hold no key), so
:meth:`SigningPolicy.check` verifies the raw frame itself, and records a
stream's timestamp only *after* its signature checks (pymavlink records it
first, so one forged frame would block the real sender's stream).

With a key, a frame is accepted when its signature is ours and its timestamp
is newer than the last one seen for its (link id, system, component) —
whatever address or link it came from — and at most :data:`MAX_AHEAD_S`
ahead of our clock; a new stream may also be at most a minute behind, as the
MAVLink guide asks. Unsigned frames are accepted only for HEARTBEAT and
RADIO_STATUS (what PX4 accepts). Without a key everything is accepted.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from vehicle_sim.mavlink.wire import Message, mav

#: 2015-01-01T00:00:00Z, the signing timestamp's epoch, as a Unix time.
SIGNING_EPOCH_UNIX_S = 1_420_070_400
#: Signing timestamp units per second (10 us).
TICKS_PER_S = 100_000
#: Accepted lead of a sender's timestamp over our clock, s.
MAX_AHEAD_S = 60.0
#: How far behind our clock a stream we have never heard may start, s.
MAX_NEW_STREAM_BEHIND_S = 60.0
#: Messages accepted unsigned while signing is on (PX4's accept-unsigned list).
UNSIGNED_OK = frozenset({mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_RADIO_STATUS})
_KEY_LEN = 32
_SIGNATURE_LEN = 13


class KeyFileError(ValueError):
    """A key file cannot be used; the message names the file and the fix."""


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key: SHA-256 of the passphrase's UTF-8 bytes (MAVProxy's ``signing setup``)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def read_key_file(path: Path) -> bytes:
    """The key from a passphrase file: its first line, without the line ending.

    Raises:
        KeyFileError: missing, unreadable, readable by group or others (like ssh), or empty.
    """
    try:
        # O_NONBLOCK: a FIFO named as the key must not hang the start
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as f:
            info = os.fstat(f.fileno())  # the file checked is the file read
            if not stat.S_ISREG(info.st_mode):
                raise KeyFileError(f"signing key {path}: not a regular file")
            if info.st_mode & 0o077:
                raise KeyFileError(
                    f"signing key {path}: permissions {stat.S_IMODE(info.st_mode):04o} are too open "
                    f"(readable by others); run chmod 600 {path}"
                )
            first = f.readline(4096)
    except OSError as exc:
        raise KeyFileError(f"signing key {path}: {exc.strerror}") from None
    try:
        passphrase = first.decode("utf-8").rstrip("\r\n")
    except UnicodeDecodeError:
        raise KeyFileError(f"signing key {path}: the first line is not UTF-8 text") from None
    if not passphrase:
        raise KeyFileError(f"signing key {path}: the first line (the passphrase) is empty")
    return key_from_passphrase(passphrase)


def is_signed(msg: Message) -> bool:
    """The frame carried a signature (checked or not)."""
    return bool(msg.get_header().incompat_flags & mav.MAVLINK_IFLAG_SIGNED)


def ticks(unix_s: float) -> int:
    """A Unix time as a signing timestamp."""
    return max(0, int((unix_s - SIGNING_EPOCH_UNIX_S) * TICKS_PER_S))


class Drop(Enum):
    """Why a frame was refused (the counters' keys): no signature, not our key, a timestamp
    not newer than its stream's last (or a new stream over a minute old), over a minute ahead."""

    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad signature"
    REPLAY = "replayed"
    AHEAD = "future-stamped"


@dataclass(frozen=True, slots=True)
class KeyChange:
    """Outcome of a SETUP_SIGNING.

    Attributes:
        accepted: the key was installed (or signing turned off).
        text: what to tell the operator.
    """

    accepted: bool
    text: str


class SigningPolicy:
    """The vehicle's signing state: key, per-stream timestamps, drop counters.

    Args:
        key: the 32-byte key, None for no signing.
        clock: Unix wall time, s.
        store: called with the new key (None: removed) whenever SETUP_SIGNING
            changes it, to persist it; None keeps keys in memory only.
    """

    def __init__(
        self,
        key: bytes | None,
        clock: Callable[[], float],
        store: Callable[[bytes | None], None] | None = None,
    ) -> None:
        self._clock = clock
        self._store = store
        self._key = key
        self._last: dict[tuple[int, int, int], int] = {}
        self.dropped: dict[Drop, int] = dict.fromkeys(Drop, 0)

    @property
    def key(self) -> bytes | None:
        """The current key (None: not signing)."""
        return self._key

    def now_ticks(self) -> int:
        """Our clock as a signing timestamp."""
        return ticks(self._clock())

    def check(self, msg: Message) -> Drop | None:
        """None to accept ``msg``, else why it is dropped (counted)."""
        if self._key is None:
            return None
        reason = self._verdict(msg)
        if reason is not None:
            self.dropped[reason] += 1
        return reason

    def _verdict(self, msg: Message) -> Drop | None:
        header = msg.get_header()
        if not is_signed(msg):
            return None if msg.get_msgId() in UNSIGNED_OK else Drop.UNSIGNED
        frame = bytes(msg.get_msgbuf())
        if len(frame) < _SIGNATURE_LEN + 12:
            return Drop.BAD_SIGNATURE
        link_id = frame[-13]
        stamp = int.from_bytes(frame[-12:-6], "little")
        expected = hashlib.sha256(self._key + frame[:-6]).digest()[:6]  # type: ignore[operator]
        if not hmac.compare_digest(expected, frame[-6:]):
            return Drop.BAD_SIGNATURE
        now = self.now_ticks()
        if stamp > now + MAX_AHEAD_S * TICKS_PER_S:
            return Drop.AHEAD
        stream = (link_id, header.srcSystem, header.srcComponent)
        last = self._last.get(stream)
        if last is None:
            if stamp < now - MAX_NEW_STREAM_BEHIND_S * TICKS_PER_S:
                return Drop.REPLAY
        elif stamp <= last:
            return Drop.REPLAY
        self._last[stream] = stamp
        return None

    def on_setup_signing(self, msg: Message, link_trusted: bool) -> KeyChange:
        """Install the key a SETUP_SIGNING carries, if its sender may set it.

        Without a key only a trusted link (serial or localhost) may set one, and
        unsigned; with a key the request must have passed :meth:`check` signed
        with it. An all-zero key turns signing off (the MAVLink rule).
        """
        if self._key is None and not link_trusted:
            return KeyChange(False, "Signing setup refused: not on a trusted link (serial or localhost)")
        if self._key is not None and not is_signed(msg):
            return KeyChange(False, "Signing setup refused: must be signed with the current key")
        new = bytes(msg.secret_key)
        if len(new) != _KEY_LEN:
            return KeyChange(False, "Signing setup refused: the key is not 32 bytes")
        self._key = None if new == bytes(_KEY_LEN) else new
        self._last.clear()
        if self._store is not None:
            self._store(self._key)
        return KeyChange(True, "Signing off" if self._key is None else "Signing key installed")


def save_state_key(state_dir: Path, key: bytes | None) -> None:
    """Persist (or remove) the key in ``state_dir/signing.key`` (hex, mode 0600, temp file then rename)."""
    path = state_dir / "signing.key"
    if key is None:
        path.unlink(missing_ok=True)
        return
    tmp = state_dir / f".signing.key.{os.getpid()}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.write(fd, key.hex().encode("ascii") + b"\n")
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)


def load_state_key(state_dir: Path) -> bytes | None:
    """The key kept in ``state_dir`` by :func:`save_state_key`, None if there is none.

    Raises:
        KeyFileError: the file is readable by others or not a key.
    """
    path = state_dir / "signing.key"
    if not path.exists():
        return None
    try:
        if path.stat().st_mode & 0o077:
            raise KeyFileError(f"signing key {path}: readable by others; run chmod 600 {path}")
        key = bytes.fromhex(path.read_text(encoding="ascii").strip())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        if isinstance(exc, KeyFileError):
            raise
        raise KeyFileError(f"signing key {path}: not a saved key ({exc})") from None
    if len(key) != _KEY_LEN:
        raise KeyFileError(f"signing key {path}: not a 32-byte key")
    return key
