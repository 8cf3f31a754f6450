"""`vehicle-sim replay LOG`: run the SR-CDKF (and/or the EKF baseline) on a real flight log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ESTIMATORS = ("srcdkf", "ekf", "both")
ATTITUDES = ("error15", "additive16")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim replay`."""
    p = sub.add_parser(
        "replay",
        help="run the navigation filter on a PX4 ULog or ArduPilot DataFlash log",
        description=(
            "Replay a real flight log through the SR-CDKF (or the EKF baseline) and compare"
            " the result with the autopilot's own onboard estimate. The format is detected"
            " from the file's first bytes (ULog or DataFlash .bin), whatever its extension."
            " Exit status: 0 when something was estimated (whatever the log lacks is said in"
            " its description), 1 when nothing at all could be (no usable IMU data, or no"
            " filter aligned), 2 for bad arguments or a file that is not a log."
        ),
    )
    p.add_argument("log", metavar="LOG", help="the log file (.ulg, .bin, .BIN, ...)")
    p.add_argument("--estimator", choices=ESTIMATORS, default="srcdkf",
                   help="filter to run (default srcdkf; both runs the two in turn)")
    p.add_argument("--attitude", choices=ATTITUDES, default="error15",
                   help="SR-CDKF attitude mode (default error15; the EKF has error15 only)")
    p.add_argument("--out", metavar="CSV",
                   help="write the estimate history as CSV (with both: CSV's name + _srcdkf / _ekf)")
    p.add_argument("--json", metavar="PATH", help="write the comparison metrics as JSON")
    p.add_argument("--plots", metavar="DIR", help="write attitude/position/velocity/test-ratio PNGs")
    p.add_argument("--from", dest="t_from_s", type=float, metavar="S",
                   help="start at this time, s on the log's own clock (as in the CSV t_s column)")
    p.add_argument("--to", dest="t_to_s", type=float, metavar="S",
                   help="stop at this time, s on the log's own clock")
    p.add_argument("--gps-delay-ms", type=float, metavar="MS",
                   help="GPS latency (default: the log's EKF2_GPS_DELAY / EK3_GPS_DELAY / EK2_GPS_DELAY /"
                        " EKF_POS_DELAY / GPS_DELAY_MS, else 110)")
    p.add_argument("--profile", default="auto", metavar="sim|real|auto|FILE",
                   help="the filter's noise profile: sim (the simulator's figures), real (PX4 EKF2's"
                        " defaults), a TOML file of NavConfig figures, or auto (default: from the log's"
                        " vibration; on a real airframe with the autopilot's own noise parameters)")
    p.set_defaults(func=main)


def _error(message: str) -> int:
    """A usage error (bad arguments, not a log, cannot write): exit 2."""
    print(f"vehicle-sim replay: error: {message}", file=sys.stderr)
    return 2


def _nothing(message: str) -> int:
    """A readable log from which nothing at all can be estimated: exit 1, with the reason."""
    print(f"vehicle-sim replay: nothing to estimate: {message}", file=sys.stderr)
    return 1


def _runs(estimator: str, attitude: str) -> list[tuple[str, str]]:
    if estimator == "both":
        return [("srcdkf", attitude), ("ekf", "error15")]
    return [(estimator, attitude)]


def csv_paths(out: str, kinds: list[str]) -> list[Path]:
    """Where each estimator's CSV goes: `out` itself, or `out` + _<kind> with several."""
    path = Path(out)
    if len(kinds) == 1:
        return [path]
    return [path.with_name(f"{path.stem}_{kind}{path.suffix or '.csv'}") for kind in kinds]


def main(args: argparse.Namespace) -> int:
    """Entry point of `vehicle-sim replay`; returns the exit code."""
    import numpy as np

    from vehicle_sim.replay import report
    from vehicle_sim.replay.formats import read_log
    from vehicle_sim.replay.logdata import LogReadError, NothingToEstimate
    from vehicle_sim.replay.metrics import compare
    from vehicle_sim.replay.plots import PlotsUnavailable, write_plots
    from vehicle_sim.nav.profile import ProfileError
    from vehicle_sim.replay.run import replay, warm_up
    from vehicle_sim.replay.tuning import tune

    if args.estimator == "ekf" and args.attitude != "error15":
        return _error("the EKF baseline has the error15 attitude only; use --attitude error15")
    runs = _runs(args.estimator, args.attitude)
    try:
        log = read_log(args.log, args.gps_delay_ms)
    except NothingToEstimate as exc:
        return _nothing(str(exc))
    except LogReadError as exc:
        return _error(str(exc))
    try:
        tuning = tune(log, args.profile)
    except ProfileError as exc:
        return _error(str(exc))
    print(report.describe_log(log))
    print("\n".join(tuning.describe()))
    if args.attitude == "additive16" and args.estimator == "both":
        print("note: the EKF baseline runs error15 (its only attitude mode)")

    from vehicle_sim.replay.baseline import madgwick

    baseline = madgwick(log, args.t_from_s, args.t_to_s)
    if baseline is None:
        print("baseline: none (a Madgwick filter needs the ahrs package, pip install 'groundnav[dev]',"
              " and magnetometer data)")
    results, summaries = [], []
    for kind, attitude in runs:
        print(f"replaying with {kind} ({attitude}) ...", file=sys.stderr, flush=True)
        try:
            warm_up(log, kind, attitude)  # so x_realtime holds no kernel compilation
            result = replay(log, kind, attitude, args.t_from_s, args.t_to_s, tuning.config)
        except LogReadError as exc:
            return _error(str(exc))
        results.append(result)
        second = compare(result, log.second_opinion) if log.second_opinion is not None else None
        summaries.append(report.summary(log, result, compare(result, log.onboard), second, tuning, baseline))
        if not np.isfinite(result.q_wxyz).any():
            print(f"{kind}: the filter never aligned ({_why_not_aligned(log)}): no estimate")
        elif not result.position_aided:
            print(f"{kind}: no position aiding in the log: attitude only (position and velocity nan)")
    print()
    print(report.format_table(summaries))

    try:
        if args.out:
            for path, result in zip(csv_paths(args.out, [k for k, _ in runs]), results):
                report.write_csv(path, result)
                print(f"wrote {path}")
        if args.json:
            report.write_json(args.json, summaries, as_list=len(runs) > 1)
            print(f"wrote {args.json}")
        if args.plots:
            for path in write_plots(args.plots, log, results):
                print(f"wrote {path}")
    except PlotsUnavailable as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot write {exc.filename or 'output'}: {exc.strerror or exc}")
    if not any(np.isfinite(r.q_wxyz).any() for r in results):
        return _nothing(f"{Path(args.log).name}: no filter aligned ({_why_not_aligned(log)})")
    return 0


def _why_not_aligned(log) -> str:
    """The likeliest reason a replay never aligned, from what the log lacks."""
    from vehicle_sim.nav.config import NavConfig

    c = NavConfig()
    if "mag" in log.absent:
        return (f"no magnetometer data: {log.absent['mag']}; a tilt-only alignment needs {c.align_wait_mag_s:.1f} s"
                f" of IMU data, the last {c.align_time_s:.1f} s steady")
    return f"it needs {c.align_time_s:.0f} s at rest and magnetometer data"
