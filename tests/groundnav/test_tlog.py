"""Telemetry logs: naming, format, readable by pymavlink's mavutil (as mavlogdump reads them)."""

import re
import time

from pymavlink import mavutil

from groundnav.config import LinkConfig
from groundnav.link import messages as mav
from groundnav.link.mavlink_io import open_link
from groundnav.link.tlog import TlogWriter, read_tlog, tlog_path

from .link_fake_vehicle import FakeVehicle


def read_with_mavutil(path):
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := log.recv_match()) is not None:
        out.append((msg.get_type(), msg.get_srcSystem(), msg._timestamp))
    return out


def test_tlog_name_is_timestamp_and_command(tmp_path):
    path = tlog_path(tmp_path, "mission upload", t_unix_s=0.0)
    assert path.parent == tmp_path
    assert re.fullmatch(r"\d{8}-\d{6}-mission-upload\.tlog", path.name)


def test_written_frames_read_back_by_mavutil_with_timestamps(tmp_path):
    path = tmp_path / "logs" / "x.tlog"
    writer = TlogWriter(path)
    enc = mav.Encoder(1, 1)
    writer.write(enc.encode(mav.make("STATUSTEXT", severity=4, text="hello")), 1_700_000_000.25)
    writer.write(enc.encode(mav.make("VFR_HUD", airspeed=0, groundspeed=3.0, heading=0, throttle=0, alt=0,
                                     climb=0)), 1_700_000_001.5)
    writer.close()
    got = read_with_mavutil(path)
    assert [(t, s) for t, s, _ in got] == [("STATUSTEXT", 1), ("VFR_HUD", 1)]
    assert abs(got[0][2] - 1_700_000_000.25) < 1e-5 and abs(got[1][2] - 1_700_000_001.5) < 1e-5
    assert [round(t, 2) for t, _ in read_tlog(path)] == [1_700_000_000.25, 1_700_000_001.5]


def test_link_records_every_frame_in_and_out(tmp_path):
    path = tmp_path / "session.tlog"
    with FakeVehicle(telemetry=True) as vehicle:
        with open_link(LinkConfig(url=vehicle.url), tlog=TlogWriter(path)) as link:
            assert link.wait_vehicle(3.0) == 1
            time.sleep(0.3)
            link.send(mav.make("PARAM_REQUEST_LIST", target_system=1, target_component=1))
            time.sleep(0.1)
        received, sent = link.messages_received, link.messages_sent  # final once closed
    got = read_with_mavutil(path)
    ours = [t for t, s, _ in got if s == 255]
    theirs = [t for t, s, _ in got if s == 1]
    assert "HEARTBEAT" in ours and "PARAM_REQUEST_LIST" in ours
    assert len(ours) == sent and len(theirs) == received
    assert {"GLOBAL_POSITION_INT", "ESTIMATOR_STATUS", "NAMED_VALUE_FLOAT"} <= set(theirs)
    stamps = [t for _, _, t in got]
    assert max(a - b for a, b in zip(stamps, stamps[1:])) < 0.05  # in/out threads interleave, in time order
    assert abs(stamps[0] - time.time()) < 60


def test_two_sessions_started_in_the_same_second_get_two_logs(tmp_path):
    first = TlogWriter(tlog_path(tmp_path, "status", t_unix_s=0.0))
    first.write(b"\xfe\x00\x00\x01\x01\x00\x00\x00", 1.0)
    first.flush()
    second = TlogWriter(tlog_path(tmp_path, "status", t_unix_s=0.0))  # truncated the first before issue 21
    third = TlogWriter(tlog_path(tmp_path, "status", t_unix_s=0.0))
    for writer in (first, second, third):
        writer.close()
    assert len({first.path, second.path, third.path}) == 3
    assert second.path.name == first.path.stem + "-2.tlog" and third.path.name == first.path.stem + "-3.tlog"
    assert len(read_tlog(first.path)) == 1
