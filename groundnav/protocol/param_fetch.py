"""Fetch a vehicle's parameters and their metadata, sans-IO (the `Station.run` machine shape).

`VersionRequest` asks for AUTOPILOT_VERSION (the UID and firmware version that key
the metadata cache). `MetadataLocation` asks for COMPONENT_METADATA, as QGC and
MAVSDK do, for the ``mftp://`` URI of the general metadata file (a vehicle that
does not answer gets PX4's ``/etc/extras/component_general.json.xz``). `ParamFetch` sends PARAM_REQUEST_LIST and collects the PARAM_VALUE stream by index;
when the stream goes quiet it asks for each missing index with PARAM_REQUEST_READ
(a few at a time, each retried), as QGC does, so a lossy link still ends with the
whole table. `MetadataFetch` reads the general file over FTP for the
parameter metadata's path (falling back to PX4's ``/etc/extras/parameters.json.xz``)
and then that file. Neither trusts a count from the wire beyond `MAX_PARAMS`.
`fetch_vehicle_params` runs them in turn on a station (the one entry point the CLI
and the TUI use, once per vehicle).
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from groundnav.link import messages as mav
from groundnav.model.param_meta import MetadataError, ParamMeta, decompress, mftp_path, parameter_uri, parse_metadata
from groundnav.protocol.ftp import FtpRead
from groundnav.protocol.params import ParamRead, decode_value, param_name

#: Parameters a vehicle may claim (PX4 has about 1500).
MAX_PARAMS = 10_000
GENERAL_PATH = "/etc/extras/component_general.json.xz"
PX4_PARAMETERS_PATH = "/etc/extras/parameters.json.xz"


#: PX4's pseudo-parameter whose UINT32 value is the hash of the whole table.
HASH_CHECK = "_HASH_CHECK"


def table_hash(values: list[tuple[str, float, bool]]) -> int:
    """CRC-32 over (name, value, is_int) in index order: the name's bytes, then the value's
    four wire bytes (int32 or float32, little-endian), as the vehicle computes `_HASH_CHECK`."""
    crc = 0
    for name, value, is_int in values:
        crc = zlib.crc32(name.encode("ascii", "replace"), crc)
        crc = zlib.crc32(struct.pack("<i", int(value)) if is_int else struct.pack("<f", value), crc)
    return crc


#: MAVLINK_MSG_ID_AUTOPILOT_VERSION, MAVLINK_MSG_ID_COMPONENT_METADATA, MAV_CMD_REQUEST_MESSAGE.
AUTOPILOT_VERSION_ID = 148
COMPONENT_METADATA_ID = 397
MAV_CMD_REQUEST_MESSAGE = 512
#: COMMAND_ACK results that mean "the message is coming".
_ACK_OK = (0, 5)  # MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS


class MessageRequest:
    """Ask for one message (MAV_CMD_REQUEST_MESSAGE), resending; `result` is what `_take` makes of it.

    A refusal (COMMAND_ACK for the request, not accepted) or no answer within
    `timeout_s` ends with `_absent()`.

    Args:
        target_system, target_component: the vehicle.
        resend_s: resend period, s.
        timeout_s: give up after this long, s.
    """

    msg_id = 0
    msg_name = ""

    def __init__(self, target_system: int, target_component: int = 1, resend_s: float = 0.5, timeout_s: float = 2.0) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self.resend_s = resend_s
        self.timeout_s = timeout_s
        self.result: Any = None
        self._next_s = math.inf
        self._deadline_s = math.inf

    @property
    def done(self) -> bool:
        """True once answered, refused or timed out."""
        return self.result is not None

    def _take(self, msg: Any) -> Any:
        """The result made of the answer."""
        raise NotImplementedError

    def _absent(self) -> Any:
        """The result when there is no answer."""
        raise NotImplementedError

    def _request(self) -> Any:
        return mav.make("COMMAND_LONG", target_system=self.target_system, target_component=self.target_component,
                        command=MAV_CMD_REQUEST_MESSAGE, confirmation=0, param1=self.msg_id,
                        param2=0, param3=0, param4=0, param5=0, param6=0, param7=0)  # fmt: skip

    def start(self, now_s: float) -> list[Any]:
        """Send the request."""
        self._next_s, self._deadline_s = now_s + self.resend_s, now_s + self.timeout_s
        return [self._request()]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Take the target's answer (or its refusal)."""
        if self.done or msg.get_srcSystem() != self.target_system:
            return []
        kind = msg.get_type()
        if kind == self.msg_name:
            self.result = self._take(msg)
        elif kind == "COMMAND_ACK" and msg.command == MAV_CMD_REQUEST_MESSAGE and msg.result not in _ACK_OK:
            self.result = self._absent()
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Resend, or end without an answer."""
        if self.done:
            return []
        if now_s >= self._deadline_s:
            self.result = self._absent()
            return []
        if now_s >= self._next_s:
            self._next_s = now_s + self.resend_s
            return [self._request()]
        return []


@dataclass(frozen=True)
class VehicleVersion:
    """What AUTOPILOT_VERSION identifies (zeros when the vehicle did not answer)."""

    uid: int = 0
    flight_sw_version: int = 0


class VersionRequest(MessageRequest):
    """Ask for AUTOPILOT_VERSION; an unanswered ask ends with zeros."""

    msg_id = AUTOPILOT_VERSION_ID
    msg_name = "AUTOPILOT_VERSION"

    def _take(self, msg: Any) -> VehicleVersion:
        uid = int(msg.uid) or int.from_bytes(bytes(msg.uid2)[:8], "little")
        return VehicleVersion(uid, int(msg.flight_sw_version))

    def _absent(self) -> VehicleVersion:
        return VehicleVersion()


@dataclass(frozen=True)
class GeneralMetadata:
    """Where COMPONENT_METADATA says the general metadata file is.

    Attributes:
        path: its FTP path; PX4's `GENERAL_PATH` when the vehicle did not say (or said nonsense).
        crc: its CRC32 as the vehicle announced it (0: unknown).
        announced: the vehicle answered with a usable URI.
        text: one line for the user.
    """

    path: str = GENERAL_PATH
    crc: int = 0
    announced: bool = False
    text: str = f"no COMPONENT_METADATA: trying {GENERAL_PATH}"


class MetadataLocation(MessageRequest):
    """Ask for COMPONENT_METADATA: the general metadata file's URI (PX4's path when unanswered)."""

    msg_id = COMPONENT_METADATA_ID
    msg_name = "COMPONENT_METADATA"

    def _take(self, msg: Any) -> GeneralMetadata:
        uri = msg.uri if isinstance(msg.uri, str) else bytes(msg.uri).decode("ascii", "replace")
        uri = uri.split("\x00", 1)[0]
        path = mftp_path(uri, self.target_component)
        if path is None:
            return GeneralMetadata(text=f"COMPONENT_METADATA names {uri[:100]!r}, not a file of this component: trying {GENERAL_PATH}")
        return GeneralMetadata(path, int(msg.file_crc), True, f"COMPONENT_METADATA: {uri}")

    def _absent(self) -> GeneralMetadata:
        return GeneralMetadata()


@dataclass(frozen=True)
class ParamValue:
    """One parameter's value as the vehicle reported it."""

    name: str
    value: float
    is_int: bool
    index: int


@dataclass(frozen=True)
class FetchResult:
    """How a fetch ended.

    Attributes:
        ok: every index 0..count-1 arrived.
        values: name -> value, in index order.
        count: the vehicle's param_count.
        text: one line for the user.
    """

    ok: bool
    values: dict[str, ParamValue]
    count: int
    text: str


class ParamFetch:
    """Download the whole parameter table.

    Args:
        target_system, target_component: the vehicle.
        quiet_s: after this long without a new value, ask for the missing ones, s.
        resend_s: resend a PARAM_REQUEST_READ (or the list request) after this long, s.
        retries: resends per missing index (and of the first list request).
        batch: missing indices asked for at once.
        on_progress: called with (received, count) as values arrive.
    """

    def __init__(
        self,
        target_system: int,
        target_component: int = 1,
        quiet_s: float = 0.3,
        resend_s: float = 0.5,
        retries: int = 5,
        batch: int = 10,
        on_progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self.quiet_s = quiet_s
        self.resend_s = resend_s
        self.retries = retries
        self.batch = batch
        self.on_progress = on_progress
        self.result: FetchResult | None = None
        self.count = 0
        self._by_index: dict[int, ParamValue] = {}
        self._last_new_s = 0.0
        self._asked: dict[int, tuple[float, int]] = {}  # index -> (resend at, tries)
        self._list_tries = 0

    @property
    def done(self) -> bool:
        """True once the table is complete or the fetch gave up."""
        return self.result is not None

    @property
    def received(self) -> int:
        """Distinct indices received so far."""
        return len(self._by_index)

    def _list_request(self) -> Any:
        return mav.make("PARAM_REQUEST_LIST", target_system=self.target_system, target_component=self.target_component)

    def _read_request(self, index: int) -> Any:
        return mav.make("PARAM_REQUEST_READ", target_system=self.target_system,
                        target_component=self.target_component, param_id="", param_index=index)  # fmt: skip

    def start(self, now_s: float) -> list[Any]:
        """Ask for the list."""
        self._last_new_s = now_s
        return [self._list_request()]

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Take a PARAM_VALUE from the vehicle."""
        if self.done or msg.get_type() != "PARAM_VALUE" or msg.get_srcSystem() != self.target_system:
            return []
        if msg.get_srcComponent() != self.target_component:
            return []
        count, index = int(msg.param_count), int(msg.param_index)
        if not 0 < count <= MAX_PARAMS or not 0 <= index < count:
            return []  # a PARAM_VALUE answering a set by name may carry index 65535: not ours
        if count != self.count:  # first value, or the vehicle's table changed: start over
            self.count, self._by_index, self._asked = count, {}, {}
        if index not in self._by_index:
            value, is_int = decode_value(msg)
            self._by_index[index] = ParamValue(param_name(msg), value, is_int, index)
            self._asked.pop(index, None)
            self._last_new_s = now_s
            if self.on_progress is not None:
                self.on_progress(len(self._by_index), count)
        if len(self._by_index) == count:
            self._finish(True, f"{count} parameters")
        return []

    def on_tick(self, now_s: float) -> list[Any]:
        """Ask again for the list (nothing came) or for the missing indices (the stream stopped)."""
        if self.done:
            return []
        if not self.count:
            if now_s - self._last_new_s < self.resend_s:
                return []
            if self._list_tries >= self.retries:
                self._finish(False, f"no PARAM_VALUE from vehicle {self.target_system}")
                return []
            self._list_tries += 1
            self._last_new_s = now_s
            return [self._list_request()]
        if now_s - self._last_new_s < self.quiet_s:
            return []
        out = []
        for index, (due_s, tries) in list(self._asked.items()):
            if now_s >= due_s:
                if tries >= self.retries:
                    missing = self.count - len(self._by_index)
                    self._finish(False, f"{missing} of {self.count} parameters did not arrive (index {index} first)")
                    return []
                self._asked[index] = (now_s + self.resend_s, tries + 1)
                out.append(self._read_request(index))
        for index in range(self.count):
            if len(self._asked) >= self.batch:
                break
            if index not in self._by_index and index not in self._asked:
                self._asked[index] = (now_s + self.resend_s, 1)
                out.append(self._read_request(index))
        return out

    def _finish(self, ok: bool, text: str) -> None:
        values = {p.name: p for _, p in sorted(self._by_index.items())}
        self.result = FetchResult(ok, values, self.count, text)


@dataclass(frozen=True)
class MetadataResult:
    """The parameter metadata, or why there is none."""

    ok: bool
    text: str
    params: dict[str, ParamMeta] = field(default_factory=dict)
    #: The decompressed JSON document (what the cache keeps).
    raw: str = ""


class MetadataFetch:
    """Read the parameter metadata over FTP: the general file for its path, then the file.

    Args:
        target_system, target_component: the vehicle.
        general_path: the general file's FTP path (COMPONENT_METADATA's, see `MetadataLocation`).
        read: FtpRead keyword arguments (resend_s, retries).
    """

    def __init__(self, target_system: int, target_component: int = 1, general_path: str = GENERAL_PATH, **read: Any) -> None:
        self.target_system = target_system
        self.target_component = target_component
        self._read_args = read
        self._ftp = self._reader(general_path)
        self._path = ""
        self.result: MetadataResult | None = None

    def _reader(self, path: str, seq: int | None = None) -> FtpRead:
        return FtpRead(path, self.target_system, self.target_component, seq=seq, **self._read_args)

    @property
    def done(self) -> bool:
        """True once the metadata was read or could not be."""
        return self.result is not None

    def start(self, now_s: float) -> list[Any]:
        """Start reading the general metadata."""
        return self._ftp.start(now_s)

    def on_message(self, msg: Any, now_s: float) -> list[Any]:
        """Pass FTP replies to the current read."""
        return self._step(self._ftp.on_message(msg, now_s), now_s)

    def on_tick(self, now_s: float) -> list[Any]:
        """Let the current read retry."""
        return self._step(self._ftp.on_tick(now_s), now_s)

    def _step(self, out: list[Any], now_s: float) -> list[Any]:
        if self.done or not self._ftp.done:
            return out
        read = self._ftp.result
        if not self._path:  # the general file was read (or is absent): now the parameter file
            self._path = (parameter_uri(read.data, self.target_component) if read.ok else None) or PX4_PARAMETERS_PATH
            self._ftp = self._reader(self._path, seq=self._ftp.seq + 1)
            return out + self._ftp.start(now_s)
        if not read.ok:
            self.result = MetadataResult(False, read.text)
            return out
        try:
            params = parse_metadata(read.data)
        except MetadataError as exc:
            self.result = MetadataResult(False, f"{self._path}: {exc}")
            return out
        json_text = (decompress(read.data) if read.data[:6] == b"\xfd7zXZ\x00" else read.data).decode()
        self.result = MetadataResult(True, f"metadata for {len(params)} parameters", params, json_text)
        return out


@dataclass(frozen=True)
class VehicleParams:
    """A vehicle's parameters with their metadata, as `fetch_vehicle_params` found them.

    Attributes:
        values: name -> value (empty when values were not asked for or did not arrive).
        metadata: name -> metadata (empty when the vehicle serves none).
        version: the vehicle's identity (zeros when unknown).
        complete: every value arrived (True when values were not asked for).
        text: one line per step for the user.
    """

    values: dict[str, ParamValue]
    metadata: dict[str, ParamMeta]
    version: VehicleVersion
    complete: bool
    text: tuple[str, ...]


def fetch_vehicle_params(
    station: Any,
    sysid: int,
    cache: Any | None = None,
    values: bool = True,
    on_progress: Callable[[int, int], None] | None = None,
    compid: int = 1,
    on_note: Callable[[str], None] | None = None,
) -> VehicleParams:
    """Identity, metadata (from `cache` when it has this vehicle's, else by FTP from where
    COMPONENT_METADATA points; cached by UID, firmware and that file's CRC) and values.

    Args:
        station: anything with ``run(machine, timeout_s)`` (a `groundnav.station.Station`).
        sysid, compid: the vehicle.
        cache: a `groundnav.formats.param_cache.ParamCache`, or None for no cache. Cached values
            are used when the vehicle's ``_HASH_CHECK`` equals their hash; otherwise (or when the
            vehicle does not answer it within a second) every value is fetched and cached.
        values: also fetch every value (PARAM_REQUEST_LIST, then reads by index).
        on_progress: (received, count) while values arrive.
        on_note: each step's one line as it ends (they are also in the result's ``text``).
    """
    from groundnav.formats.param_cache import vehicle_key

    notes: list[str] = []

    def note(line: str) -> None:
        notes.append(line)
        if on_note is not None:
            on_note(line)

    version = station.run(VersionRequest(sysid, compid), timeout_s=10.0)
    general = station.run(MetadataLocation(sysid, compid), timeout_s=10.0)
    key = vehicle_key(version.uid, version.flight_sw_version, general.crc)
    metadata = cache.load(key) if cache is not None and key is not None else None
    if metadata is not None:
        note(f"metadata for {len(metadata)} parameters from the cache ({key})")
    else:
        note(general.text)
        fetched = station.run(MetadataFetch(sysid, compid, general.path), timeout_s=60.0)
        note(fetched.text if fetched.ok else f"no parameter metadata: {fetched.text}")
        metadata = fetched.params
        if fetched.ok and cache is not None and key is not None:
            try:
                cache.store(key, fetched.raw)
            except OSError as exc:
                note(f"cannot cache the metadata: {exc}")
    if not values:
        return VehicleParams({}, metadata, version, True, tuple(notes))
    cached = cache.load_values(key) if cache is not None and key is not None else None
    if cached:
        check = ParamRead(HASH_CHECK, sysid, compid, timeout_s=1.0)
        answer = station.run(check, timeout_s=10.0)
        # UINT32 travels bytewise; ParamRead decodes it as the signed int32 of the same bits
        if answer.ok and int(answer.echoed) & 0xFFFFFFFF == table_hash(cached):
            note(f"{len(cached)} parameters from the cache (the vehicle's {HASH_CHECK} matches)")
            rows = {n: ParamValue(n, v, i, k) for k, (n, v, i) in enumerate(cached)}
            return VehicleParams(rows, metadata, version, True, tuple(notes))
    result = station.run(ParamFetch(sysid, compid, on_progress=on_progress), timeout_s=120.0)
    note(result.text)
    if result.ok and cache is not None and key is not None:
        try:
            cache.store_values(key, [(p.name, p.value, p.is_int) for p in result.values.values()])
        except OSError as exc:
            note(f"cannot cache the values: {exc}")
    return VehicleParams(result.values, metadata, version, result.ok, tuple(notes))
