"""groundnav's FTP client, parameter fetch and metadata fetch against the vehicle's own
services (vehicle_sim's FtpService and ParamService), over a lossy in-memory link on a fake clock."""

from __future__ import annotations

import json
import lzma
import math
import zlib

import pytest

from groundnav.link import messages as mav
from groundnav.model.param_meta import MetadataError, mftp_path, parse_metadata
from groundnav.protocol.ftp import FtpList, FtpRead
from groundnav.protocol.param_fetch import MetadataFetch, MetadataLocation, ParamFetch
from tests.groundnav.mission_harness import LossyLink
from vehicle_sim.autopilot.params import PARAMS, ParamStore
from vehicle_sim.mavlink.ftp import FtpService
from vehicle_sim.mavlink.metadata import build_component_metadata, ftp_files, parameters_json
from vehicle_sim.mavlink.params import ParamService
from vehicle_sim.mavlink.routing import Sender
from vehicle_sim.mavlink.statustext import StatusTextService


class Served:
    """A vehicle_sim service behind the harness's server shape (messages in, messages out)."""

    def __init__(self, service) -> None:
        self.service = service

    def on_message(self, msg, now_s):
        sender = Sender(0, msg.get_srcSystem(), msg.get_srcComponent())
        return [out.msg for out in self.service.on_message(msg, sender, now_s)]

    def on_tick(self, now_s):
        tick = getattr(self.service, "on_tick", None)
        return [out.msg for out in tick(now_s)] if tick else []


BLOB = bytes(range(256)) * 40  # 10240 bytes: 43 packets, three bursts


@pytest.mark.parametrize("loss", [0.0, 0.2])
def test_burst_read_gets_the_whole_file_through_loss(loss):
    link = LossyLink(loss=loss, seed=3)
    server = Served(FtpService({"/d/blob.bin": BLOB}))
    result = link.run(FtpRead("/d/blob.bin", 1), server, max_s=120)
    assert result.ok, result.text
    assert result.data == BLOB
    if loss:
        assert link.dropped["gcs"] + link.dropped["vehicle"] > 0
    else:  # the last thing sent closes the session (delivered after the harness stopped)
        for _, _, side, data in link._queue:
            for msg in link.vehicle.receive(data) if side == "gcs" else []:
                server.on_message(msg, link.now_s)
        assert not server.service._sessions


def test_missing_file_is_reported_by_name():
    result = LossyLink().run(FtpRead("/nope.bin", 1), Served(FtpService({"/a": b"x"})))
    assert not result.ok and "file not found" in result.text and "/nope.bin" in result.text


def test_silent_vehicle_gives_up_after_the_retries():
    class Silent:
        def on_message(self, msg, now_s):
            return []

        def on_tick(self, now_s):
            return []

    link = LossyLink()
    read = FtpRead("/x", 1, resend_s=0.5, retries=3)
    result = link.run(read, Silent(), max_s=60)
    assert not result.ok and "3 retries" in result.text
    assert link.sent["gcs"] == 4 and link.now_s == pytest.approx(2.0, abs=0.05)


def test_list_directory():
    files = ftp_files()
    result = LossyLink(loss=0.2, seed=1).run(FtpList("/etc/extras", 1), Served(FtpService(files)), max_s=60)
    assert result.ok
    assert {(k, n) for k, n, _ in result.entries} == {("F", "parameters.json.xz"), ("F", "component_general.json.xz")}
    sizes = {n: s for _, n, s in result.entries}
    assert sizes["parameters.json.xz"] == len(files["/etc/extras/parameters.json.xz"])


@pytest.mark.parametrize("loss", [0.0, 0.15])
def test_metadata_fetch_follows_component_general_and_decodes_every_parameter(loss):
    result = LossyLink(loss=loss, seed=5).run(MetadataFetch(1), Served(FtpService(ftp_files())), max_s=120)
    assert result.ok, result.text
    assert set(result.params) == {p.name for p in PARAMS}
    for p in PARAMS:
        meta = result.params[p.name]
        assert (meta.min, meta.max, meta.units, meta.description) == (p.min, p.max, p.unit, p.description)
        assert meta.is_int == (p.type == 6) and meta.values == p.values
    acc = result.params["NAV_ACC_RAD"]
    assert acc.check(-1) == "NAV_ACC_RAD: -1 is outside its range [0.05, 200] m"
    assert acc.check(3.0) == ""
    assert result.params["NAV_DLL_ACT"].value_name(2) == "Return to launch"


def test_metadata_falls_back_to_px4_path_without_component_general():
    files = {k: v for k, v in ftp_files().items() if "general" not in k}
    result = LossyLink().run(MetadataFetch(1), Served(FtpService(files)))
    assert result.ok and len(result.params) == len(PARAMS)


def test_corrupt_or_oversized_metadata_is_an_error_not_a_crash():
    with pytest.raises(MetadataError, match="not valid xz"):
        parse_metadata(b"\xfd7zXZ\x00garbage")
    bomb = lzma.compress(b" " * (9 << 20), format=lzma.FORMAT_XZ)
    with pytest.raises(MetadataError, match="more than"):
        parse_metadata(bomb)
    meta = parse_metadata(b'{"parameters": [{"name": "A", "min": "x", "max": 1e999}, {"name": 5}, 7]}')
    assert list(meta) == ["A"] and math.isnan(meta["A"].min)


@pytest.mark.parametrize("loss", [0.0, 0.3])
def test_param_fetch_completes_the_table_with_reads_by_index(loss):
    store = ParamStore({"NAV_ACC_RAD": 4.5})
    service = ParamService(store, StatusTextService())
    seen = []
    fetch = ParamFetch(1, on_progress=lambda got, count: seen.append((got, count)))
    link = LossyLink(loss=loss, seed=11)
    result = link.run(fetch, Served(service), max_s=120)
    assert result.ok, result.text
    assert result.count == len(PARAMS) and len(result.values) == len(PARAMS)
    assert result.values["NAV_ACC_RAD"].value == 4.5
    assert result.values["SYS_AUTOSTART"].value == 4001 and result.values["SYS_AUTOSTART"].is_int
    assert seen[-1] == (len(PARAMS), len(PARAMS)) and [g for g, _ in seen] == sorted(g for g, _ in seen)


def test_param_fetch_gives_up_naming_what_is_missing():
    class Silent:
        def on_message(self, msg, now_s):
            return []

        def on_tick(self, now_s):
            return []

    result = LossyLink().run(ParamFetch(1, retries=2), Silent(), max_s=60)
    assert not result.ok and "no PARAM_VALUE" in result.text


def test_a_second_transfer_from_the_same_peer_is_not_answered_by_the_replay_of_the_first():
    server = Served(FtpService({"/a": b"first", "/b": b"second"}))
    assert LossyLink().run(FtpRead("/a", 1), server).data == b"first"
    assert LossyLink().run(FtpRead("/b", 1), server).data == b"second"


class Vehicle:
    """The vehicle's parameter, FTP and identity services behind one server."""

    def __init__(self) -> None:
        from vehicle_sim.mavlink.identity import build_autopilot_version

        self.store = ParamStore()
        self.params = Served(ParamService(self.store, StatusTextService()))
        self.serve(ftp_files())
        self.version = build_autopilot_version
        self.seen: list[str] = []

    def on_message(self, msg, now_s):
        kind = msg.get_type()
        self.seen.append(kind)
        if kind == "FILE_TRANSFER_PROTOCOL":
            return self.ftp.on_message(msg, now_s)
        if kind == "COMMAND_LONG" and msg.command == 512 and msg.param1 == 148:
            return [self.version()]
        if kind == "COMMAND_LONG" and msg.command == 512 and msg.param1 == 397:
            return [build_component_metadata(self.files, 0)]
        return self.params.on_message(msg, now_s)

    def serve(self, files) -> None:
        """Serve these metadata files (and announce their CRC)."""
        self.files = files
        self.ftp = Served(FtpService(files))

    def on_tick(self, now_s):
        return self.params.on_tick(now_s)


class HarnessStation:
    """`Station.run` over the lossy in-memory link."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle

    def run(self, machine, timeout_s):
        return LossyLink(loss=0.05, seed=len(self.vehicle.seen)).run(machine, self.vehicle, max_s=timeout_s)


def test_a_reconnect_takes_metadata_and_values_from_the_cache_while_the_hash_matches(tmp_path):
    from groundnav.formats.param_cache import ParamCache
    from groundnav.protocol.param_fetch import fetch_vehicle_params
    from vehicle_sim.mavlink.identity import UID

    vehicle, cache = Vehicle(), ParamCache(tmp_path)
    first = fetch_vehicle_params(HarnessStation(vehicle), 1, cache)
    assert first.complete and len(first.values) == len(PARAMS) and len(first.metadata) == len(PARAMS)
    assert first.version.uid == UID

    vehicle.seen.clear()
    again = fetch_vehicle_params(HarnessStation(vehicle), 1, cache)
    assert again.complete and "from the cache" in again.text[0] and "_HASH_CHECK matches" in again.text[1]
    assert {k: v.value for k, v in again.values.items()} == {k: v.value for k, v in first.values.items()}
    assert "FILE_TRANSFER_PROTOCOL" not in vehicle.seen and "PARAM_REQUEST_LIST" not in vehicle.seen

    vehicle.store.set("NAV_ACC_RAD", 7.0)  # changed meanwhile (another ground station): the hash differs
    vehicle.seen.clear()
    changed = fetch_vehicle_params(HarnessStation(vehicle), 1, cache)
    assert "PARAM_REQUEST_LIST" in vehicle.seen and changed.values["NAV_ACC_RAD"].value == 7.0


def test_metadata_changed_under_the_same_firmware_is_fetched_again_by_its_announced_crc(tmp_path):
    from dataclasses import replace

    from groundnav.formats.param_cache import ParamCache
    from groundnav.protocol.param_fetch import fetch_vehicle_params
    from vehicle_sim.mavlink.metadata import GENERAL_PATH, PARAMETERS_PATH, component_general_json

    vehicle, cache = Vehicle(), ParamCache(tmp_path)
    assert fetch_vehicle_params(HarnessStation(vehicle), 1, cache, values=False).metadata["NAV_ACC_RAD"].max == 200.0
    wider = [replace(p, max=500.0) if p.name == "NAV_ACC_RAD" else p for p in PARAMS]  # a new table, same version
    params_xz = lzma.compress(json.dumps(parameters_json(wider)).encode(), format=lzma.FORMAT_XZ)
    general_xz = lzma.compress(json.dumps(component_general_json(params_xz)).encode(), format=lzma.FORMAT_XZ)
    vehicle.serve({GENERAL_PATH: general_xz, PARAMETERS_PATH: params_xz})
    vehicle.seen.clear()
    again = fetch_vehicle_params(HarnessStation(vehicle), 1, cache, values=False)
    assert "FILE_TRANSFER_PROTOCOL" in vehicle.seen and again.metadata["NAV_ACC_RAD"].max == 500.0


class MetadataVehicle:
    """FTP plus MAV_CMD_REQUEST_MESSAGE(397): answered with `announce`, or denied when it is None."""

    def __init__(self, files, announce) -> None:
        self.ftp = Served(FtpService(files))
        self.announce = announce

    def on_message(self, msg, now_s):
        if msg.get_type() != "COMMAND_LONG":
            return self.ftp.on_message(msg, now_s)
        ok = self.announce is not None and int(msg.param1) == 397
        ack = mav.make("COMMAND_ACK", command=msg.command, result=0 if ok else 2)
        return [ack, self.announce] if ok else [ack]

    def on_tick(self, now_s):
        return []


def test_metadata_location_takes_the_vehicles_component_metadata():
    files = ftp_files()
    general = LossyLink().run(MetadataLocation(1), MetadataVehicle(files, build_component_metadata(files, 5)))
    assert general.announced and general.path == "/etc/extras/component_general.json.xz"
    assert general.crc == zlib.crc32(files[general.path])


def test_metadata_is_found_wherever_component_metadata_points():
    old = ftp_files()
    params = old["/etc/extras/parameters.json.xz"]
    doc = {"version": 1, "metadataTypes": [{"type": 1, "uri": "mftp://[;comp=1]/fs/meta/params.json.xz"}]}
    files = {"/fs/meta/general.json": json.dumps(doc).encode(), "/fs/meta/params.json.xz": params}
    uri = mav.make("COMPONENT_METADATA", time_boot_ms=0, file_crc=0, uri="mftp://[;comp=1]/fs/meta/general.json")
    vehicle = MetadataVehicle(files, uri)
    general = LossyLink(loss=0.2, seed=2).run(MetadataLocation(1), vehicle, max_s=30)
    assert general.announced and general.path == "/fs/meta/general.json"
    result = LossyLink().run(MetadataFetch(1, 1, general.path), vehicle)
    assert result.ok and len(result.params) == len(PARAMS)
    assert not LossyLink().run(MetadataFetch(1), vehicle).ok  # PX4's paths alone would not find it


def test_a_vehicle_without_component_metadata_gets_px4s_path_at_once():
    link = LossyLink()
    general = link.run(MetadataLocation(1, timeout_s=5.0), MetadataVehicle({}, None))
    assert not general.announced and general.path == "/etc/extras/component_general.json.xz"
    assert link.now_s < 0.5  # the DENIED ack ends it, not the timeout


@pytest.mark.parametrize(
    ("uri", "path"),
    [
        ("mftp://etc/extras/component_general.json.xz", "/etc/extras/component_general.json.xz"),  # PX4
        ("mftp://[;comp=1]/etc/extras/p.json", "/etc/extras/p.json"),  # the MAVLink spec's form
        ("mftp://[;comp=2]/etc/extras/p.json", None),  # another component's
        ("mftp://[;comp=1/etc/p.json", None),
        ("https://example.com/p.json", None),
        ("mftp://etc/../../secret", None),
        ("mftp://" + "a/" * 120, None),
    ],
)
def test_mftp_uris_become_paths_of_this_component_only(uri, path):
    assert mftp_path(uri, 1) == path
