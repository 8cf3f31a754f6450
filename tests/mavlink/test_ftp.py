"""The vehicle's read-only MAVLink FTP: the protocol rules, and pymavlink's (MAVProxy's) client."""

from __future__ import annotations

import io
import json
import lzma
import socket
import struct
import threading

import pytest

from tests.mavlink.harness import Harness, of_type
from tests.mavlink.scripted_vehicle import ScriptedVehicle
from vehicle_sim.autopilot.params import PARAMS, Param, ParamType
from vehicle_sim.mavlink.ftp import DATA_MAX, FtpService, Nak, Op, Packet, parse_payload
from vehicle_sim.mavlink.metadata import PARAMETERS_PATH, parameter_entry, parameters_json
from vehicle_sim.mavlink.routing import Sender
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url
from vehicle_sim.mavlink.wire import mav

FILES = {"/etc/extras/a.bin": bytes(range(256)) * 4, "/etc/b.txt": b"hello", "/top.txt": b""}
PEER = Sender(0, 255, 190)


def ask(service: FtpService, packet: Packet, sender: Sender = PEER) -> list[Packet]:
    msg = mav.MAVLink_file_transfer_protocol_message(0, 1, 1, packet.to_payload())
    return [parse_payload(out.msg.payload) for out in service.on_message(msg, sender, 0.0)]


def path(text: str) -> bytes:
    return text.encode()


def test_list_directory_gives_files_with_sizes_then_eof():
    ftp = FtpService(FILES)
    (reply,) = ask(ftp, Packet(7, 0, Op.LIST_DIRECTORY, data=path("/")))
    assert reply.opcode == Op.ACK and reply.seq == 8 and reply.req_opcode == Op.LIST_DIRECTORY
    assert reply.data.split(b"\x00")[:-1] == [b"Detc", b"Ftop.txt\t0"]
    (end,) = ask(ftp, Packet(9, 0, Op.LIST_DIRECTORY, offset=2, data=path("/")))
    assert end.opcode == Op.NAK and end.data == bytes([Nak.EOF])
    (sub,) = ask(ftp, Packet(11, 0, Op.LIST_DIRECTORY, data=path("etc/")))
    assert sub.data.split(b"\x00")[:-1] == [b"Dextras", b"Fb.txt\t5"]


def test_unknown_directory_and_file_are_not_found():
    ftp = FtpService(FILES)
    (listing,) = ask(ftp, Packet(1, 0, Op.LIST_DIRECTORY, data=path("/nope")))
    (opened,) = ask(ftp, Packet(3, 0, Op.OPEN_FILE_RO, data=path("/etc/../../etc/passwd")))
    assert listing.data == bytes([Nak.FILE_NOT_FOUND]) and opened.data == bytes([Nak.FILE_NOT_FOUND])


def test_open_read_and_burst_return_the_file_in_order():
    ftp = FtpService(FILES, burst_packets=3)
    content = FILES["/etc/extras/a.bin"]
    (opened,) = ask(ftp, Packet(1, 0, Op.OPEN_FILE_RO, data=path("/etc/extras/a.bin")))
    assert opened.opcode == Op.ACK and struct.unpack("<I", opened.data)[0] == len(content)
    session = opened.session
    (read,) = ask(ftp, Packet(3, session, Op.READ_FILE, offset=100, data=bytes(50)))
    assert read.data == content[100:150] and read.offset == 100
    burst = ask(ftp, Packet(5, session, Op.BURST_READ_FILE, offset=0, data=bytes(200)))
    assert [p.seq for p in burst] == [6, 7, 8] and [p.burst_complete for p in burst] == [False, False, True]
    assert b"".join(p.data for p in burst) == content[:600] and [p.offset for p in burst] == [0, 200, 400]
    tail = ask(ftp, Packet(9, session, Op.BURST_READ_FILE, offset=1000, data=bytes(200)))
    assert len(tail) == 1 and tail[0].data == content[1000:] and tail[0].burst_complete
    (eof,) = ask(ftp, Packet(11, session, Op.BURST_READ_FILE, offset=1024, data=bytes(200)))
    assert eof.opcode == Op.NAK and eof.data == bytes([Nak.EOF])


def test_sessions_belong_to_the_peer_that_opened_them_and_are_bounded():
    ftp = FtpService(FILES, max_sessions=2)
    other = Sender(0, 66, 190)
    sessions = [ask(ftp, Packet(2 * i, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))[0].session for i in range(2)]
    (full,) = ask(ftp, Packet(10, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    assert full.data == bytes([Nak.NO_SESSIONS_AVAILABLE])
    (stolen,) = ask(ftp, Packet(1, sessions[0], Op.READ_FILE, data=bytes(5)), other)
    assert stolen.data == bytes([Nak.INVALID_SESSION])
    (closed,) = ask(ftp, Packet(12, sessions[0], Op.TERMINATE_SESSION))
    assert closed.opcode == Op.ACK
    (again,) = ask(ftp, Packet(14, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    assert again.opcode == Op.ACK and again.session == sessions[0]
    ask(ftp, Packet(16, 0, Op.RESET_SESSIONS))
    assert ask(ftp, Packet(18, sessions[1], Op.READ_FILE, data=bytes(5)))[0].data == bytes([Nak.INVALID_SESSION])


def test_writes_are_refused_and_the_tree_is_unchanged():
    ftp = FtpService(FILES)
    for i, op in enumerate((Op.CREATE_FILE, Op.WRITE_FILE, Op.REMOVE_FILE, Op.RENAME, Op.OPEN_FILE_WO)):
        (reply,) = ask(ftp, Packet(2 * i, 0, op, data=path("/etc/b.txt")))
        assert reply.opcode == Op.NAK and reply.data == bytes([Nak.FILE_PROTECTED])
    (unknown,) = ask(ftp, Packet(50, 0, 77))
    assert unknown.data == bytes([Nak.UNKNOWN_COMMAND])
    (opened,) = ask(ftp, Packet(52, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    assert ask(ftp, Packet(54, opened.session, Op.READ_FILE, data=bytes(10)))[0].data == b"hello"


def test_a_repeated_request_gets_the_same_reply_without_moving_the_read():
    ftp = FtpService(FILES)
    first = ask(ftp, Packet(1, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    repeat = ask(ftp, Packet(1, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    assert repeat == first  # one session opened, not two
    (second,) = ask(ftp, Packet(3, 0, Op.OPEN_FILE_RO, data=path("/etc/b.txt")))
    assert second.session == first[0].session + 1


def test_a_header_claiming_more_than_239_bytes_is_dropped_and_counted():
    ftp = FtpService(FILES)
    raw = bytearray(Packet(1, 0, Op.LIST_DIRECTORY, data=path("/")).to_payload())
    raw[4] = DATA_MAX + 1  # the size byte: seq(2) session(1) opcode(1) size(1)
    msg = mav.MAVLink_file_transfer_protocol_message(0, 1, 1, list(raw))
    assert ftp.on_message(msg, PEER, 0.0) == [] and ftp.refused == 1


def test_the_endpoint_answers_ftp_addressed_to_it_and_advertises_it():
    h = Harness()
    request = Packet(1, 0, Op.LIST_DIRECTORY, data=path("/etc/extras"))
    replies = of_type(h.send(mav.MAVLink_file_transfer_protocol_message(0, 1, 1, request.to_payload())),
                      "FILE_TRANSFER_PROTOCOL")  # fmt: skip
    assert len(replies) == 1 and (replies[0].target_system, replies[0].target_component) == (245, 190)
    assert b"Fparameters.json.xz" in parse_payload(replies[0].payload).data
    assert h.send(mav.MAVLink_file_transfer_protocol_message(0, 2, 1, request.to_payload())) == []
    from vehicle_sim.mavlink.identity import CAPABILITIES

    assert CAPABILITIES & mav.MAV_PROTOCOL_CAPABILITY_FTP


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ftp_client():
    """pymavlink's MAVFTP (MAVProxy's `ftp` module) connected to a running endpoint over UDP."""
    from pymavlink import mavutil
    from pymavlink.mavftp import MAVFTP

    port = _free_udp_port()
    link = Link(parse_url(f"udpout:127.0.0.1:{port}"))
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 1.0, io.StringIO())
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    master = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    try:
        assert master.wait_heartbeat(timeout=10) is not None
        yield MAVFTP(master, 1, 1)
    finally:
        stop.set()
        thread.join(timeout=5)
        master.close()
        link.close()


def test_pymavlink_mavftp_lists_and_downloads_the_parameter_metadata(ftp_client):
    listing = ftp_client.cmd_list(["/etc/extras"])
    assert listing.error_code == 0
    names = {entry.name: entry.size_b for entry in listing.directory_listing}
    assert set(names) == {"parameters.json.xz", "component_general.json.xz"}
    data = ftp_client.read(PARAMETERS_PATH, names["parameters.json.xz"])
    assert data is not None and len(data) == names["parameters.json.xz"]
    doc = json.loads(lzma.decompress(data))
    by_name = {p["name"]: p for p in doc["parameters"]}
    assert set(by_name) == {p.name for p in PARAMS}
    assert by_name["NAV_ACC_RAD"]["units"] == "m" and by_name["NAV_ACC_RAD"]["default"] == 3.0
    root = ftp_client.cmd_list(["/"])
    assert [(e.name, e.is_dir) for e in root.directory_listing] == [("etc", True)]


def test_metadata_carries_enum_values_decimals_and_long_descriptions_from_the_table():
    doc = parameters_json()
    by_name = {p["name"]: p for p in doc["parameters"]}
    dll = by_name["NAV_DLL_ACT"]
    assert dll["type"] == "Int32" and dll["default"] == 2 and "decimalPlaces" not in dll
    assert {v["value"]: v["description"] for v in dll["values"]} == {
        0: "None", 1: "Hold", 2: "Return to launch", 3: "Land"
    }
    assert "COM_DL_LOSS_T" in dll["longDesc"]
    assert [v["value"] for v in by_name["COM_LOW_BAT_ACT"]["values"]] == [0, 2, 3]
    assert [v["value"] for v in by_name["MIS_RTL_AFTER"]["values"]] == [0, 1]
    # REAL32: decimal places show the smallest of default/min with two significant digits
    assert by_name["MPC_XY_CRUISE"]["decimalPlaces"] == 2 and by_name["NAV_ACC_RAD"]["decimalPlaces"] == 3
    assert by_name["CDKF_GYR_NOISE"]["decimalPlaces"] == 7
    # every enum value lies in the parameter's range, and every entry has a description
    for p in PARAMS:
        assert all(p.min <= v <= p.max for v, _ in p.values), p.name
        assert by_name[p.name]["shortDesc"]


def test_a_bitmask_parameter_lists_its_bits():
    p = Param("X_MASK", ParamType.INT32, 0, 0, 3, "", "mask", bitmask=((0, "a"), (1, "b")))
    assert parameter_entry(p)["bitmask"] == [{"index": 0, "description": "a"}, {"index": 1, "description": "b"}]
