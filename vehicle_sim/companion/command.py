"""`vehicle-sim companion`: the navigation filter beside a real autopilot, or on its tlog."""

from __future__ import annotations

import argparse
import sys
import time

PUBLISH = ("odometry", "none")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim companion`."""
    p = sub.add_parser(
        "companion",
        help="run the navigation filter on a companion computer beside a PX4/ArduPilot autopilot",
        description=(
            "Run the SR-CDKF (or the EKF baseline) on an autopilot's live sensor streams, as a"
            " companion computer (component 191) does, and publish its estimate as ODOMETRY about"
            " the autopilot's local origin; or, with --replay, on a recorded telemetry log (.tlog),"
            " as fast as it runs and with the same result every time. Exit status: 0 when the"
            " filter estimated something, 1 when it never aligned, 2 for bad arguments or files."
        ),
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--connect", metavar="URL",
                     help="the autopilot's link: udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT,"
                          " tcp:HOST:PORT, or a serial device DEVICE[,BAUD] (/dev/ttyAMA0,921600)")
    src.add_argument("--replay", metavar="FILE.tlog", help="run on a recorded telemetry log instead")
    p.add_argument("--gcs", metavar="URL", help="forward traffic both ways to a ground station (e.g. udpout:127.0.0.1:14550)")
    p.add_argument("--publish", choices=PUBLISH, default="odometry",
                   help="odometry (default): send ODOMETRY, ESTIMATOR_STATUS and NAMED_VALUE_FLOATs;"
                        " none: only listen")
    p.add_argument("--estimator", choices=("srcdkf", "ekf"), default="srcdkf", help="filter (default srcdkf)")
    p.add_argument("--profile", default="auto", metavar="sim|real|auto|FILE",
                   help="the filter's noise profile (default auto: from the IMU's vibration in its first"
                        " 2 s of data)")
    p.add_argument("--gps-delay-ms", type=float, default=110.0, metavar="MS",
                   help="the GPS receiver's latency GPS_RAW_INT times are corrected by (default 110)")
    p.add_argument("--log", metavar="FILE.csv",
                   help="write the estimate per IMU sample, with the autopilot's own (ap_ columns)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="live: stop after S seconds")
    p.set_defaults(func=main)


def _error(message: str) -> int:
    print(f"vehicle-sim companion: error: {message}", file=sys.stderr)
    return 2


def main(args: argparse.Namespace) -> int:
    """Entry point of `vehicle-sim companion`; returns the exit code."""
    import math

    from vehicle_sim.companion.pipeline import Pipeline
    from vehicle_sim.nav.profile import ProfileError

    if not (math.isfinite(args.gps_delay_ms) and 0.0 <= args.gps_delay_ms < 1000.0):
        return _error(f"--gps-delay-ms must be between 0 and 1000, got {args.gps_delay_ms}")
    if args.replay and args.gcs:
        return _error("--gcs needs a live link (--connect), not --replay")
    log = None
    try:
        if args.log:
            from vehicle_sim.companion.csvlog import CsvLog

            log = CsvLog(args.log)
        pipeline = Pipeline(args.estimator, args.profile, args.gps_delay_ms / 1000.0,
                            on_imu=log.row if log else None)
    except ProfileError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot write {args.log}: {exc.strerror or exc}")
    try:
        if args.replay:
            code = _replay(args, pipeline)
        else:
            from vehicle_sim.companion.live import run_live

            code = run_live(args, pipeline)
    finally:
        if log is not None:
            try:
                log.close()
            except OSError as exc:
                print(f"vehicle-sim companion: error: cannot write {args.log}: {exc.strerror or exc}",
                      file=sys.stderr)
                code = 2
    if code == 0 and log is not None:
        print(f"wrote {args.log} ({log.rows} rows)")
    return code


def _replay(args: argparse.Namespace, pipeline) -> int:
    from vehicle_sim.companion.offline import run_tlog
    from vehicle_sim.companion.report import describe
    from vehicle_sim.companion.tlog import TlogError

    t0 = time.perf_counter()
    try:
        run = run_tlog(args.replay, pipeline)
    except TlogError as exc:
        return _error(str(exc))
    wall_s = time.perf_counter() - t0
    print(f"{args.replay}: {run.messages} messages from system {run.system_id}, {run.span_s:.1f} s of log"
          f" ({run.undecodable} undecodable records), replayed in {wall_s:.1f} s")
    print("\n".join(describe(pipeline, run.span_s)))
    if not pipeline.aligned:
        print("vehicle-sim companion: nothing estimated: the filter never aligned (it needs HIGHRES_IMU or"
              " SCALED_IMU with a magnetometer, and 1 s at rest)", file=sys.stderr)
        return 1
    return 0
