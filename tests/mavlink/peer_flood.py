"""Measure `vehicle-sim run`'s CPU while 1,000 source ports each send one byte every 5 s.

Issue 21 item 5: every sender used to become a peer that each telemetry frame was
also sent to (83 % CPU measured then). Run from the repository root::

    python -m tests.mavlink.peer_flood            # prints CPU % quiet and flooded, JSON

The vehicle runs in a subprocess with ``udpin:127.0.0.1:0`` links; CPU is its
user+system time over a wall window (``/proc/PID/stat``), so Linux only.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import subprocess
import sys
import time

_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS_PER_S  # utime, stime


def _cpu_pct(pid: int, window_s: float, during=None) -> float:
    start_cpu, start = _cpu_s(pid), time.monotonic()
    while time.monotonic() - start < window_s:
        if during is not None:
            during()
        time.sleep(0.01)
    return 100.0 * (_cpu_s(pid) - start_cpu) / (time.monotonic() - start)


def main(argv: list[str] | None = None) -> int:
    """Run the measurement; prints a JSON object."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ports", type=int, default=1000, help="source ports (default 1000)")
    parser.add_argument("--period", type=float, default=5.0, help="seconds between a port's bytes (default 5)")
    parser.add_argument("--window", type=float, default=20.0, help="measuring window, s (default 20)")
    args = parser.parse_args(argv)
    proc = subprocess.Popen(
        [sys.executable, "-m", "vehicle_sim", "run", "--gcs", "udpin:127.0.0.1:0", "--api", "udpin:127.0.0.1:0"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    socks: list[socket.socket] = []
    try:
        port = None
        for line in proc.stdout:
            match = re.search(r"gcs link \S+ \(local port (\d+)\)", line)
            port = int(match.group(1)) if match else port
            if "vehicle-sim: ready" in line:
                break
        assert port is not None
        time.sleep(2.0)
        quiet = _cpu_pct(proc.pid, args.window)
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(args.ports)]
        next_i, t0 = 0, time.monotonic()

        def send_due() -> None:
            nonlocal next_i
            due = int((time.monotonic() - t0) / args.period * args.ports)
            while next_i < due:
                socks[next_i % args.ports].sendto(b"\x00", ("127.0.0.1", port))
                next_i += 1

        _cpu_pct(proc.pid, args.period, send_due)  # every port has spoken once
        flooded = _cpu_pct(proc.pid, args.window, send_due)
        print(json.dumps({"ports": args.ports, "period_s": args.period, "cpu_pct_quiet": round(quiet, 1),
                          "cpu_pct_flooded": round(flooded, 1)}))
    finally:
        for s in socks:
            s.close()
        proc.terminate()
        proc.wait(timeout=10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
