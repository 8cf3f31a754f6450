"""`vehicle-sim campaign CAMPAIGN.toml`: a Monte-Carlo campaign of eval flights on Dask.

Samples each run from the campaign file, flies it with every estimator on the
same sensor streams, on a LocalCluster (one single-threaded worker process per
core) or on a running Dask cluster (``--scheduler``), and writes
``DIR/runs.parquet`` as runs finish, then ``DIR/summary.json`` and the PNGs.
"""

from __future__ import annotations

import argparse
import sys

#: The default output directory: ``campaign-<name>`` in the working directory.
DEFAULT_OUT = "campaign-{name}"


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim campaign`."""
    p = sub.add_parser(
        "campaign",
        help="Monte-Carlo campaign of eval flights on Dask (a laptop or a cluster)",
        description="Fly a campaign file's runs (sampled wind, sensor errors, faults; every estimator on "
        "the same sensor streams) on Dask and summarise them. CAMPAIGN is a .toml file or a shipped name "
        "(smoke, loop, hover: missions/campaigns/).",
    )
    p.add_argument("campaign", metavar="CAMPAIGN")
    p.add_argument("--runs", type=_positive, metavar="N", help="number of runs (default: the file's runs)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://HOST:8786 (default: a local cluster)")
    p.add_argument("--workers", type=_positive, metavar="K",
                   help="local cluster worker processes (default: one per core; not with --scheduler)")
    p.add_argument("--out", metavar="DIR", help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--resume", action="store_true", help="keep the runs already in DIR and fly only the missing ones")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--histories", action="store_true",
                   help="also keep each flight's closed-loop histories: one compressed .npz per run and estimator "
                   "in DIR/histories/ (about 1 MB per simulated minute); with --resume, runs recorded without "
                   "them are flown again for them")
    p.set_defaults(func=main)


def _fail(message: str) -> int:
    print(f"vehicle-sim campaign: error: {message}", file=sys.stderr)
    return 2


def _report(summary: dict) -> str:
    """A few lines of the summary: runs, requirement pass fractions, the paired headline differences."""
    lines = [f"campaign {summary['campaign']}: {summary['runs_recorded']} runs recorded"]
    for kind, s in summary["estimators"].items():
        reqs = ", ".join(f"{name} {r['pass_fraction']:.0%} of {r['runs']}" for name, r in s["requirements"].items())
        nees = s["nees_monte_carlo"]
        nees_text = (f"; MC NEES mean {nees['nees_mc_mean']:.2f} (band {nees['nees_mc_band'][0]:.2f}-"
                     f"{nees['nees_mc_band'][1]:.2f}, {nees['nees_mc_band_fraction']:.0%} of epochs inside)"
                     if nees and nees["nees_mc_mean"] is not None else "")
        lines.append(f"  {kind}: {s['runs']} flown, {s['failed']} failed; {reqs or 'no requirement scored'}{nees_text}")
    pairs = summary.get("paired_srcdkf_minus_ekf", {}).get("figures", {})
    for fig in ("estimation.horizontal_rmse_m", "hover_true.max_horizontal_m", "mission.max_track_deviation_true_m",
                "estimation.max_attitude_error_deg"):
        if fig in pairs and pairs[fig]["mean"] is not None:
            d = pairs[fig]
            p = "" if d["p_value"] is None else f", p = {d['p_value']:.3g}"
            lines.append(f"  srcdkf - ekf {fig}: {d['mean']:+.3g} [{d['ci'][0]:+.3g}, {d['ci'][1]:+.3g}] "
                         f"over {d['runs']} runs{p}")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of `vehicle-sim campaign`; 2 on bad input, 130 when interrupted."""
    from vehicle_sim.campaign import engine, spec
    from vehicle_sim.campaign.results import ResultsError
    from vehicle_sim.world.config import ConfigError

    if args.scheduler and args.workers:
        return _fail("--workers sizes the local cluster; with --scheduler the cluster has the workers it has")
    try:
        campaign = spec.load(args.campaign)
    except ConfigError as exc:
        return _fail(str(exc))
    out = args.out or DEFAULT_OUT.format(name=campaign.name)
    try:
        outcome = engine.run_campaign(campaign, args.runs or campaign.runs, out, args.scheduler, args.workers,
                                      args.resume, plots_wanted=not args.no_plots, keep_histories=args.histories)
    except (ResultsError, engine.EngineError) as exc:
        return _fail(str(exc))
    if outcome.interrupted:
        return 130
    print(_report(outcome.summary))
    for path in outcome.written:
        print(f"campaign: wrote {path}", file=sys.stderr)
    return 0
