"""Soak `vehicle-sim run` for a long time and check it does not degrade (`make soak`).

A script, not a test: one hour by default. It starts the vehicle (`--speed 8` by
default) with its GCS link sending to this script, which is a groundnav `Station`:
uploads a 20-item mission around the vehicle, arms and starts it, then every cycle
downloads the mission, while recording every HEARTBEAT's wall-clock arrival, the per-minute rate of
each telemetry message and the vehicle process's resident memory (``/proc/PID/status``).
``--flood-hz N`` adds a second client that sends N PARAM_REQUEST_LIST per second to the
vehicle's API link (the request flood of issue 21 item 5).

Pass/fail, printed with the figures (and written with ``--json PATH``):
RSS growth from the end of the first window to the end < 5 %, no heartbeat gap > 1.5 s,
every telemetry stream's per-window rate within 10 % of its median (the first window,
with the take-off, is left out of the rates), every mission download completed. Exit 0 on pass, 1 on
fail, 2 when the vehicle did not come up.

    python -m tests.soak --duration-s 3600 --speed 8        # make soak
    python -m tests.soak --duration-s 120 --window-s 20     # a short check of the script
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from groundnav.config import load_config, with_overrides
from groundnav.link import messages as mav
from groundnav.model.mission import waypoint
from groundnav.protocol.command import CommandSender, arm, mission_start
from groundnav.protocol.mission import MissionDownload, MissionUpload
from groundnav.station import Station

#: Streams whose rate is checked (the ones `vehicle-sim run` sends on a GCS link).
CHECKED_STREAMS = ("HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS", "VFR_HUD", "LOCAL_POSITION_NED")
RSS_GROWTH_MAX = 0.05
HEARTBEAT_GAP_MAX_S = 1.5
RATE_DEVIATION_MAX = 0.10


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


class _Recorder:
    """Counts every message per window and records heartbeat arrivals (receive thread)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.window = Counter()
        self.heartbeats: list[float] = []

    def __call__(self, msg, now_s: float) -> None:
        if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            return
        with self.lock:
            name = msg.get_type()
            self.window[name] += 1
            if name == "HEARTBEAT":
                self.heartbeats.append(time.monotonic())

    def take_window(self) -> Counter:
        with self.lock:
            out, self.window = self.window, Counter()
            return out


def _flood(port: int, rate_hz: float, stop: threading.Event, sent: list[int]) -> None:
    encoder = mav.Encoder(77, 190)
    frame = encoder.encode(mav.make("PARAM_REQUEST_LIST", target_system=1, target_component=1))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        period = 1.0 / rate_hz
        next_t = time.monotonic()
        while not stop.is_set():
            sock.sendto(frame, ("127.0.0.1", port))
            sent[0] += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))


def _run_command(station: Station, request) -> bool:
    sender = CommandSender(request, target_system=1, source_system=station.config.link.source_system)
    result = station.run(sender, timeout_s=15.0)
    return result is not None and result.ok


@contextmanager
def vehicle_sim(*args: str) -> Iterator[tuple[subprocess.Popen, IO[bytes]]]:
    """`vehicle-sim run ARGS` and its output file; stopped on exit with its process group
    (so the child that compiles the kernels stops with it)."""
    log = tempfile.TemporaryFile()
    vehicle = subprocess.Popen([sys.executable, "-m", "vehicle_sim", "run", *args], stdin=subprocess.DEVNULL,
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    try:
        yield vehicle, log
    finally:
        os.killpg(vehicle.pid, signal.SIGTERM)
        try:
            vehicle.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(vehicle.pid, signal.SIGKILL)
        log.close()


def boot_error(station: Station, vehicle: subprocess.Popen, log: IO[bytes], timeout_s: float) -> str | None:
    """None once the vehicle streams positions (the boot heartbeat comes first, telemetry once
    the kernels are compiled); else what went wrong with the vehicle's last output."""
    booted = station.wait_vehicle(180.0) == 1 and station.wait_for(
        1, lambda snap: snap.lat_deg is not None, timeout_s) is not None  # fmt: skip
    if booted and vehicle.poll() is None:
        return None
    log.seek(0)
    return f"no telemetry within {timeout_s:.0f} s; vehicle-sim said: {log.read().decode()[-2000:]}"


def _window_load(windows: list[dict], t_s: float) -> float | None:
    """The 1-minute load average sampled at the end of the window holding t_s."""
    return next((w["load_1min"] for w in windows if w["t_s"] >= t_s), None)


def soak(
    duration_s: float, speed: float, window_s: float, cycle_s: float, flood_hz: float, boot_timeout_s: float = 900.0
) -> dict:
    """Run the soak; returns the figures (see the module docstring)."""
    gcs_port, api_port = free_udp_port(), free_udp_port()
    config = with_overrides(load_config(None), link={"url": f"udpin:127.0.0.1:{gcs_port}"}, log={"enabled": False})
    stop = threading.Event()
    flood_sent = [0]
    with vehicle_sim("--speed", str(speed), "--gcs", f"udpout:127.0.0.1:{gcs_port}",
                     "--api", f"udpin:127.0.0.1:{api_port}") as (vehicle, log), \
            Station.open(config, log_name="soak") as station:  # fmt: skip
        try:
            error = boot_error(station, vehicle, log, boot_timeout_s)
            if error is not None:
                return {"error": error}
            recorder = _Recorder()
            station.link.subscribe(recorder)
            here = station.snapshot(1)
            items = tuple(  # a 20-item lawnmower of 80 x 60 m around the vehicle
                waypoint(here.lat_deg + 2e-4 * (i % 5), here.lon_deg + 2e-4 * (i // 5), 15.0) for i in range(20)
            )
            upload = station.run(MissionUpload(items, target_system=1, target_component=1), timeout_s=30.0)
            flying = all(_run_command(station, request) for request in (arm(), mission_start()))
            if flood_hz > 0:
                threading.Thread(target=_flood, args=(api_port, flood_hz, stop, flood_sent), daemon=True).start()
            windows: list[dict] = []
            cycles = failed_cycles = 0
            start = time.monotonic()
            next_window = start + window_s
            next_cycle = start
            recorder.take_window()
            while time.monotonic() - start < duration_s:
                now = time.monotonic()
                if now >= next_cycle:
                    next_cycle += cycle_s
                    cycles += 1
                    download = station.run(MissionDownload(target_system=1), timeout_s=30.0)
                    if download is None or not download.ok:
                        failed_cycles += 1
                if now >= next_window:
                    counts = recorder.take_window()
                    windows.append({"t_s": round(now - start, 1), "rss_mb": _rss_mb(vehicle.pid),
                                    "load_1min": os.getloadavg()[0],
                                    "rates_hz": {k: counts[k] / window_s for k in CHECKED_STREAMS}})  # fmt: skip
                    print(f"soak: {windows[-1]['t_s']:7.0f} s  rss {windows[-1]['rss_mb']:.1f} MB  "
                          f"heartbeat {windows[-1]['rates_hz']['HEARTBEAT']:.2f} Hz", file=sys.stderr, flush=True)
                    next_window += window_s
                time.sleep(min(0.2, max(0.0, min(next_window, next_cycle) - time.monotonic())))
            with recorder.lock:
                beats = list(recorder.heartbeats)
        finally:
            stop.set()
    gaps = [b - a for a, b in zip(beats, beats[1:])]
    # the longest gaps with when they ended and the host's load then, to tell load from a fault
    worst = sorted(range(len(gaps)), key=gaps.__getitem__, reverse=True)[:10]
    longest_gaps = [{"gap_s": round(gaps[i], 3), "t_s": round(beats[i + 1] - start, 1),
                     "load_1min": _window_load(windows, beats[i + 1] - start)} for i in worst]  # fmt: skip
    rss = [w["rss_mb"] for w in windows if w["rss_mb"] is not None]
    steady = windows[1:]  # the first window holds the take-off and the mode changes
    deviation = {}
    for name in CHECKED_STREAMS:
        rates = [w["rates_hz"][name] for w in steady]
        median = statistics.median(rates) if rates else 0.0
        deviation[name] = max(abs(r - median) / median for r in rates) if median > 0 else None
    figures = {
        "duration_s": duration_s, "speed": speed, "window_s": window_s, "flood_hz": flood_hz,
        "flood_sent": flood_sent[0], "upload": str(upload), "upload_ok": bool(upload is not None and upload.ok),
        "flying": flying,
        "cycles": cycles, "failed_cycles": failed_cycles,
        "rss_first_mb": rss[0] if rss else None, "rss_last_mb": rss[-1] if rss else None,
        "rss_growth": (rss[-1] - rss[0]) / rss[0] if len(rss) > 1 else None,
        "heartbeats": len(beats), "max_heartbeat_gap_s": max(gaps) if gaps else None,
        "longest_heartbeat_gaps": longest_gaps,
        "load_1min_mean": statistics.fmean([w["load_1min"] for w in windows]) if windows else None,
        "rate_median_hz": {n: statistics.median([w["rates_hz"][n] for w in steady]) for n in CHECKED_STREAMS}
        if steady else {},
        "rate_max_deviation": deviation, "windows": windows,
    }  # fmt: skip
    figures["pass"] = bool(
        figures["rss_growth"] is not None and figures["rss_growth"] < RSS_GROWTH_MAX
        and figures["max_heartbeat_gap_s"] is not None and figures["max_heartbeat_gap_s"] <= HEARTBEAT_GAP_MAX_S
        and all(d is not None and d <= RATE_DEVIATION_MAX for d in deviation.values())
        and failed_cycles == 0 and figures["upload_ok"] and flying
    )
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tests.soak", description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=3600.0, help="wall-clock length (default 3600)")
    parser.add_argument("--speed", type=float, default=8.0, help="vehicle-sim --speed (default 8)")
    parser.add_argument("--window-s", type=float, default=60.0, help="rate and RSS window (default 60)")
    parser.add_argument("--cycle-s", type=float, default=30.0, help="mission download every S (default 30)")
    parser.add_argument("--flood-hz", type=float, default=0.0, help="PARAM_REQUEST_LIST per second from a 2nd client")
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the figures here")
    args = parser.parse_args(argv)
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    figures = soak(args.duration_s, args.speed, args.window_s, args.cycle_s, args.flood_hz)
    summary = {k: v for k, v in figures.items() if k != "windows"}
    print(json.dumps(summary, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    if "error" in figures:
        return 2
    return 0 if figures["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
