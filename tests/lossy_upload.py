"""20-item uploads to `vehicle-sim run` through the lossy proxy: the issue-21 figure, end to end.

A script, not a test (it boots the simulator): the vehicle listens on its GCS link,
the proxy sits in front of it dropping `--loss` of the datagrams each way (plus 5 %
duplicated, 5 % reordered, 5-15 ms delay), and a groundnav `Station` uploads the same
20-item mission `--runs` times, checking after each that the vehicle's list, downloaded
over a clean link, equals the file. Prints the count and the median time; exit 0 when
every run succeeded.

    python -m tests.lossy_upload --runs 10 --loss 0.3
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import replace

from groundnav.config import load_config, with_overrides
from groundnav.model.mission import waypoint
from groundnav.protocol.mission import MissionDownload, MissionUpload
from groundnav.station import Station
from tests.lossy_proxy import Impairment, LossyProxy
from tests.soak import boot_error, free_udp_port, vehicle_sim


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.lossy_upload", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="uploads (default 10)")
    parser.add_argument("--loss", type=float, default=0.3, help="loss each way (default 0.3)")
    args = parser.parse_args(argv)
    port = free_udp_port()
    impairment = Impairment(loss=args.loss, duplicate=0.05, reorder=0.05, delay_s=0.005, jitter_s=0.01)
    clean = with_overrides(load_config(None), link={"url": f"udpout:127.0.0.1:{port}"}, log={"enabled": False})
    times, ok = [], 0
    with vehicle_sim("--gcs", f"udpin:127.0.0.1:{port}", "--api", f"udpout:127.0.0.1:{free_udp_port()}") as (
        vehicle,
        log,
    ):
        with Station.open(clean, log_name="lossy") as station:
            error = boot_error(station, vehicle, log, 900.0)
            if error is not None:
                print(error, file=sys.stderr)
                return 2
            here = station.snapshot(1)
        items = tuple(waypoint(round(here.lat_deg + 1e-4 * (i % 5), 7), round(here.lon_deg + 1e-4 * (i // 5), 7),
                               10.0 + i) for i in range(20))  # fmt: skip
        for run in range(args.runs):
            with LossyProxy(("127.0.0.1", port), impairment, seed=run) as proxy:
                config = replace(clean, link=replace(clean.link, url=proxy.url))
                with Station.open(config, log_name="lossy") as station:
                    station.wait_vehicle(30.0)
                    start = time.monotonic()
                    result = station.run(MissionUpload(items, target_system=1, target_component=1), timeout_s=120.0)
                    elapsed_s = time.monotonic() - start
            with Station.open(clean, log_name="lossy") as station:
                station.wait_vehicle(10.0)
                download = MissionDownload(target_system=1)
                station.run(download, timeout_s=30.0)
                same = [(i.lat_deg, i.lon_deg, i.alt_m) for i in download.items] == [
                    (i.lat_deg, i.lon_deg, i.alt_m) for i in items]  # fmt: skip
            good = result is not None and result.ok and same
            ok += good
            times.append(elapsed_s)
            print(f"run {run + 1}: {'ok' if good else 'FAILED'} in {elapsed_s:.1f} s ({result}); "
                  f"dropped {proxy.stats['a_to_b'].loss_fraction:.0%} up, {proxy.stats['b_to_a'].loss_fraction:.0%} down",
                  file=sys.stderr, flush=True)  # fmt: skip
    print(json.dumps({"runs": args.runs, "ok": ok, "loss": args.loss, "median_s": round(statistics.median(times), 2),
                      "max_s": round(max(times), 2)}))  # fmt: skip
    return 0 if ok == args.runs else 1


if __name__ == "__main__":
    sys.exit(main())
