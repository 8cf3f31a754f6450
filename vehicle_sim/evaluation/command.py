"""`vehicle-sim eval SCENARIO`: reproduce one of the paper's experiments and score it.

Runs headless, shows progress on stderr, prints the paper's figures beside the
measured ones (SR-CDKF beside EKF with ``--estimator both``, on the same seed and
so the same sensor streams), and optionally writes the JSON report and the
paper-style figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim eval`."""
    p = sub.add_parser(
        "eval",
        help="fly one of the paper's experiments and score it against the paper",
        description="Fly a scenario headless and print the paper's figures beside ours. SCENARIO is "
        "hover, loop, gps-outage, faults, agile, or a path to a .plan / .waypoints mission or a "
        "scenario .toml (see missions/scenarios/).",
    )
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--estimator", choices=("srcdkf", "ekf", "both"), default="srcdkf",
                   help="navigation filter (both: SR-CDKF then EKF on the same seed)")
    p.add_argument("--attitude", choices=("error15", "additive16"), default="error15",
                   help="SR-CDKF attitude mode (the EKF baseline is error15 only)")
    p.add_argument("--seed", type=int, default=0, help="world seed (default 0)")
    p.add_argument("--duration", type=float, metavar="S", help="cut the run to S simulated seconds")
    p.add_argument("--json", metavar="PATH", help="write the report JSON here (a list of two with both)")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures into DIR")
    p.set_defaults(func=main)


def _write_json(path: Path, payload: object) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")
    tmp.replace(path)


def main(args: argparse.Namespace) -> int:
    """Entry point of `vehicle-sim eval`; returns the exit code (2 on bad input)."""
    from vehicle_sim.evaluation import plots, report, runner, scenarios
    from vehicle_sim.world.config import ConfigError

    def fail(message: str) -> int:
        print(f"vehicle-sim eval: error: {message}", file=sys.stderr)
        return 2

    kinds = [("srcdkf", args.attitude), ("ekf", "error15")] if args.estimator == "both" else [
        (args.estimator, args.attitude)]
    try:
        for kind, mode in kinds:
            runner.check_choice(kind, mode)
        scenario = scenarios.resolve(args.scenario)
        if args.duration is not None:
            if not 0.0 < args.duration <= 7200.0:
                return fail(f"--duration must be in (0, 7200] s, got {args.duration}")
            scenario = scenario.shortened(args.duration)
        if args.plots:
            plots.require_matplotlib()
    except (ConfigError, ValueError, RuntimeError) as exc:
        return fail(str(exc))
    runs = []
    for kind, mode in kinds:
        label = f"{scenario.name} / {kind}" + ("" if mode == "error15" else f" / {mode}")

        def progress(t_s: float, label: str = label) -> None:
            print(f"eval {label}: {t_s:5.0f} / {scenario.duration_s:.0f} s simulated", file=sys.stderr, flush=True)

        print(f"eval {label}: {scenario.description}", file=sys.stderr, flush=True)
        try:
            run = runner.run(scenario, kind, mode, args.seed, progress)
        except ValueError as exc:
            return fail(str(exc))
        rep = run.report
        print(f"eval {label}: done, {rep['sim_duration_s']:.0f} s simulated in {rep['wall_s']:.1f} s "
              f"({rep['realtime_factor']:.1f}x real time, {rep['exit_reason']})", file=sys.stderr, flush=True)
        runs.append(run)
    reports = [r.report for r in runs]
    print(report.format_table(reports))
    if args.json:
        _write_json(Path(args.json), reports if len(reports) > 1 else reports[0])
    if args.plots:
        for path in plots.write_plots(runs, args.plots):
            print(f"eval: wrote {path}", file=sys.stderr)
    return 0
