"""Two ground stations upload at once to one simulated vehicle (issue 21, item 1).

The vehicle is vehicle_sim's real endpoint and UDP transport around a scripted
flight computer, in a thread; the ground stations are groundnav stations (and
once the CLI) in two more threads, each with its own socket and component id.
"""

from __future__ import annotations

import io
import threading

import pytest

from groundnav import cli
from groundnav.config import Config, with_overrides
from groundnav.formats.mission_file import save_mission
from groundnav.model.mission import Mission, waypoint
from groundnav.protocol.mission import MissionUpload, TransferStatus
from groundnav.station import Station
from tests.mavlink.scripted_vehicle import HOME_LAT_DEG, HOME_LON_DEG, ScriptedVehicle
from vehicle_sim.mavlink.runner import Runner
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url

N_ITEMS = 20


def _items(east_deg: float) -> tuple:
    return tuple(waypoint(HOME_LAT_DEG + i * 1e-5, HOME_LON_DEG + east_deg, 10.0 + i) for i in range(N_ITEMS))


@pytest.fixture
def vehicle():
    link = Link(parse_url("udpin:127.0.0.1:0"))
    scripted = ScriptedVehicle()
    runner = Runner(scripted, [link], [LinkKind.GCS], 1.0, io.StringIO())
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    yield scripted, f"udpout:127.0.0.1:{link.local_port}"
    stop.set()
    thread.join(timeout=5)
    link.close()


def _in_threads(*jobs):
    results = [None] * len(jobs)
    barrier = threading.Barrier(len(jobs))

    def run(i, job):
        barrier.wait()
        results[i] = job()

    threads = [threading.Thread(target=run, args=(i, job)) for i, job in enumerate(jobs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    return results


def _station_upload(url: str, items: tuple):
    config = with_overrides(Config(), link={"url": url}, log={"enabled": False})
    with Station.open(config, log_name="two-stations") as station:
        link = station.config.link
        upload = MissionUpload(items, target_system=1, target_component=1,
                               own_system=link.source_system, own_component=link.source_component)
        return station.run(upload, timeout_s=30.0), link.source_component


def _mission_lats_lons(scripted) -> list[tuple[int, int]]:
    return [(i.x, i.y) for i in scripted.mission()]


def _file_lats_lons(items) -> list[tuple[int, int]]:
    return [(round(i.lat_deg * 1e7), round(i.lon_deg * 1e7)) for i in items]


def test_ten_simultaneous_pairs_of_uploads_leave_exactly_one_whole_mission(vehicle):
    scripted, url = vehicle
    a, b = _items(0.0), _items(1e-4)
    outcomes = []
    for _ in range(10):
        (ra, ca), (rb, cb) = _in_threads(lambda: _station_upload(url, a), lambda: _station_upload(url, b))
        assert ca != cb  # one component id per process (here: per station)
        assert sorted([ra.ok, rb.ok]) == [False, True], (ra, rb)
        winner, loser = (a, rb) if ra.ok else (b, ra)
        assert loser.status is TransferStatus.BUSY, loser
        assert "another ground station is transferring a mission" in loser.detail
        assert _mission_lats_lons(scripted) == _file_lats_lons(winner)
        outcomes.append(ra.ok)
    assert len(outcomes) == 10


def test_two_cli_uploads_at_once_one_exits_nonzero_saying_why(vehicle, tmp_path, capsys):
    scripted, url = vehicle
    files = []
    for name, east in (("a.plan", 0.0), ("b.plan", 1e-4)):
        path = tmp_path / name
        save_mission(Mission(items=_items(east)), path)
        files.append(path)
    codes = _in_threads(
        *(lambda f=f: cli.main(["mission", "upload", str(f), "--connect", url, "--no-log"]) for f in files)
    )
    out, err = capsys.readouterr()
    assert sorted(codes) == [0, 1], (codes, out, err)
    assert out.count(f"vehicle accepted {N_ITEMS} items") == 1, out
    assert "another ground station is transferring a mission" in out
    assert "is in use by another groundnav here" in err  # at most one of the two got 190
    winner = _items(0.0) if codes[0] == 0 else _items(1e-4)
    assert _mission_lats_lons(scripted) == _file_lats_lons(winner)
