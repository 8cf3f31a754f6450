"""``--connect URL``: the companion's event loop over real sockets.

One thread, `select` on the autopilot's link and the ground station's: the
autopilot's frames feed `AutopilotLink` and the pipeline and go on to the
ground station byte for byte (the mavlink-router job); the ground station's go
to the autopilot unchanged. Timers on the monotonic clock send the heartbeat,
TIMESYNC and stream requests (`link.AutopilotLink.due`), ODOMETRY at
`ODOMETRY_HZ` and the health messages at `HEALTH_HZ`, and print what arrived
every `REPORT_S`.
"""

from __future__ import annotations

import argparse
import select
import signal
import sys
import time

from vehicle_sim.companion import publish
from vehicle_sim.companion.link import AutopilotLink
from vehicle_sim.companion.report import describe
from vehicle_sim.mavlink.transport import Link, parse_url
from vehicle_sim.mavlink.wire import Decoder

ODOMETRY_HZ = 30.0
HEALTH_HZ = 5.0
REPORT_S = 10.0


class _Side:
    """One socket link with its decoder."""

    def __init__(self, url: str) -> None:
        self.link = Link(parse_url(url))
        self.decoder = Decoder()
        self.stream = self.link.url.scheme.startswith("tcp")

    def messages(self, rec):
        return self.decoder.decode_stream(rec.data) if self.stream else self.decoder.decode_datagram(rec.data)


def run_live(args: argparse.Namespace, pipeline) -> int:
    """Run until interrupted (or ``--duration``); returns the exit code."""
    from vehicle_sim.companion.pipeline import warm_up

    print("companion: loading the filter's kernels ...", flush=True)
    warm_up(pipeline.kind)
    try:
        ap = _Side(args.connect)
        gcs = _Side(args.gcs) if args.gcs else None
    except (ValueError, OSError) as exc:
        print(f"vehicle-sim companion: error: {exc}", file=sys.stderr)
        return 2
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    state = AutopilotLink()
    publishing = args.publish == "odometry"
    clock = time.monotonic
    start = clock()
    end = None if args.duration is None else start + args.duration
    next_odom = next_health = start
    next_report = start + REPORT_S
    told = 0
    print(f"companion: listening to the autopilot on {args.connect}"
          + (f", forwarding to {args.gcs}" if gcs else "") + ("" if publishing else " (--publish none)"),
          flush=True)

    def to_autopilot(msgs) -> None:
        for m in msgs:
            data = state.pack(m)
            ap.link.send(data)
            if gcs is not None:
                gcs.link.send(data)

    try:
        while not stop and (end is None or clock() < end):
            socks = ap.link.sockets() + (gcs.link.sockets() if gcs else [])
            readable, _, _ = select.select(socks, [], [], 0.005)
            now = clock()
            for sock in readable:
                side = ap if sock in ap.link.sockets() else gcs
                for rec in side.link.read(sock):
                    msgs = side.messages(rec)
                    if msgs and rec.addr is not None:
                        side.link.add_peer(rec.addr, now)
                    if side is gcs:
                        if msgs:
                            ap.link.send(rec.data)
                        continue
                    if gcs is not None and msgs:
                        gcs.link.send(rec.data)
                    for m in msgs:
                        replies = state.on_message(m, now)
                        if state.system_id is not None and state.is_autopilot(m):
                            restarts = pipeline.restarts
                            pipeline.handle(m)
                            if pipeline.restarts != restarts:
                                state.restart_requests(now)
                        if replies:
                            to_autopilot(replies)
            to_autopilot(state.due(now))
            if state.system_id is not None and publishing:
                if now >= next_odom:
                    next_odom = max(next_odom + 1.0 / ODOMETRY_HZ, now)
                    t_us = int(state.timesync.to_companion_s(pipeline.t_s) * 1e6) if state.timesync.converged \
                        else int(now * 1e6)
                    odom = publish.odometry(pipeline, t_us)
                    if odom is not None:
                        to_autopilot([odom])
                if now >= next_health:
                    next_health = now + 1.0 / HEALTH_HZ
                    to_autopilot(publish.health(pipeline, int(now * 1e6)))
            for line in state.events[told:]:
                print(line, flush=True)
            told = len(state.events)
            for e in pipeline.new_events():
                print(f"[{e.t_s:8.2f} s] {e.text}", flush=True)
            if now >= next_report:
                next_report = now + REPORT_S
                print("\n".join(describe(pipeline, now - start, events=False)), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        ap.link.close()
        if gcs is not None:
            gcs.link.close()
    print("\n".join(describe(pipeline, clock() - start, events=False)))
    return 0 if pipeline.aligned else 1
