"""groundnav and the vehicle over a serial line (issue 17): a pseudo-terminal pair carrying
real MAVLink between vehicle_sim's Runner (scripted vehicle, serial link) and groundnav."""

from __future__ import annotations

import io
import threading

import pytest

from groundnav import cli
from groundnav.config import Config, LinkConfig, with_overrides
from groundnav.formats.mission_file import save_mission
from groundnav.link.mavlink_io import LinkError, open_link
from groundnav.model.mission import Mission, waypoint
from groundnav.protocol.mission import MissionDownload
from groundnav.station import Station
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle
from tests.serial_pair import serial_pair
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url


@pytest.fixture
def radio():
    """(ground-station device, scripted vehicle): the vehicle runs on the other end of the pair."""
    with serial_pair() as (vehicle_end, gcs_end):
        link = Link(parse_url(f"serial:{vehicle_end}:57600"))
        scripted = ScriptedVehicle()
        runner = Runner(scripted, [link], [LinkKind.GCS], 1.0, io.StringIO())
        stop = threading.Event()
        thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
        thread.start()
        yield gcs_end, scripted
        stop.set()
        thread.join(timeout=5)
        link.close()


def test_mission_upload_over_a_serial_line_reaches_the_vehicle_and_downloads_back(radio, tmp_path, capsys):
    device, scripted = radio
    items = tuple(waypoint(HOME_LAT_DEG + i * 1e-4, HOME_LON_DEG, 10.0 + i) for i in range(8))
    plan = tmp_path / "radio.plan"
    save_mission(Mission(items=items), plan)
    code = cli.main(["mission", "upload", str(plan), "--connect", f"{device},57600", "--no-log"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "vehicle accepted 8 items" in out
    assert [(i.x, i.y) for i in scripted.mission()] == [(round(i.lat_deg * 1e7), round(i.lon_deg * 1e7)) for i in items]
    config = with_overrides(Config(), link={"url": device, "baud": 57600}, log={"enabled": False})
    with Station.open(config, log_name="serial") as station:
        sysid = station.wait_vehicle(10.0)
        assert sysid == 1
        link = station.config.link
        download = MissionDownload(1, 1, own_system=link.source_system, own_component=link.source_component)
        assert station.run(download, timeout_s=30.0).ok
        assert [round(i.lat_deg * 1e7) for i in download.items] == [i.x for i in scripted.mission()]
        snap = station.wait_for(sysid, lambda s: s.lat_deg is not None, 10.0)
        assert snap is not None and snap.lat_deg == pytest.approx(HOME_LAT_DEG, abs=1e-4)


def test_a_missing_device_or_a_bad_baud_is_a_plain_error(tmp_path):
    with pytest.raises(LinkError, match="no such device /dev/ttyNOPE0"):
        open_link(LinkConfig(url="/dev/ttyNOPE0,57600"))
    for bad in ("/dev/ttyS0,fast", "/dev/ttyS0,12"):
        with pytest.raises(LinkError, match="baud .* is not a whole number in 1200..4000000"):
            open_link(LinkConfig(url=bad))
