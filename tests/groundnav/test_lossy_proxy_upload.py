"""A 20-item upload through the lossy UDP proxy at 30 % loss each way: 10 of 10 (issue 21).

Real sockets: groundnav's link and `MissionUpload` on one side, the loopback vehicle
double with the PX4-like mission server on the other, the proxy dropping 30 % of the
datagrams each way and duplicating, reordering and delaying some. The ten uploads run at
once (one vehicle and one proxy each) to keep the test to seconds.
"""

from __future__ import annotations

import statistics
import time
from concurrent.futures import ThreadPoolExecutor

from groundnav.config import load_config, with_overrides
from groundnav.model.mission import waypoint
from groundnav.protocol.mission import MissionUpload
from groundnav.protocol.mission_server import MissionServer
from groundnav.station import Station
from tests.groundnav.link_fake_vehicle import FakeVehicle
from tests.lossy_proxy import Impairment, LossyProxy

ITEMS = tuple(waypoint(round(47.39 + i * 1e-5, 7), round(8.54 + (i % 7) * 1e-5, 7), 10.0 + i) for i in range(20))
LINK = Impairment(loss=0.3, duplicate=0.05, reorder=0.05, delay_s=0.005, jitter_s=0.01)
RUNS = 10


def _upload(seed: int) -> tuple[bool, float, dict]:
    server = MissionServer()
    with FakeVehicle(mission_server=server, heartbeat_hz=4.0) as vehicle, \
            LossyProxy(("127.0.0.1", vehicle.port), LINK, seed=seed) as proxy:  # fmt: skip
        config = with_overrides(load_config(None), link={"url": proxy.url}, log={"enabled": False})
        with Station.open(config, log_name="lossy") as station:
            sysid = station.wait_vehicle(10.0)
            assert sysid == 1
            start = time.monotonic()
            result = station.run(MissionUpload(ITEMS, target_system=1, target_component=1), timeout_s=60.0)
            elapsed_s = time.monotonic() - start
        ok = result is not None and result.ok and server.lists[0] == ITEMS
        return ok, elapsed_s, {k: s.loss_fraction for k, s in proxy.stats.items()}


def test_twenty_item_upload_at_30_percent_loss_each_way_succeeds_10_of_10():
    with ThreadPoolExecutor(RUNS) as pool:
        runs = list(pool.map(_upload, range(RUNS)))
    assert [ok for ok, _, _ in runs] == [True] * RUNS
    losses = [loss for _, _, stats in runs for loss in stats.values()]
    assert 0.2 < statistics.mean(losses) < 0.4  # the proxy did drop what it was told to
    print(f"20-item upload, 30 % loss each way: {RUNS}/{RUNS}, median {statistics.median(t for _, t, _ in runs):.1f} s")


def test_proxy_impairs_each_direction_as_configured():
    import socket
    import threading

    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(0.5)
    got: list[int] = []

    def drain() -> None:
        try:
            while True:
                got.append(int.from_bytes(sink.recv(10), "big"))
        except TimeoutError:
            pass

    src = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with LossyProxy(sink.getsockname(), Impairment(loss=0.25, duplicate=0.2, reorder=0.2), seed=3) as proxy:
        reader = threading.Thread(target=drain)
        reader.start()
        for i in range(400):
            src.sendto(i.to_bytes(2, "big"), ("127.0.0.1", proxy.port))
            if i % 20 == 19:
                time.sleep(0.01)  # socket buffers must not be what drops them
        reader.join()
    stats = proxy.stats["a_to_b"]
    assert stats.received == 400 and len(got) == stats.delivered
    assert 0.18 < stats.loss_fraction < 0.32 and stats.duplicated > 40 and stats.reordered > 40
    assert len(got) > len(set(got)) and got != sorted(got)
    src.close()
    sink.close()
