"""`vehicle-sim eval SCENARIO`: reproduce one of the paper's experiments and score it.

Runs headless, shows progress on stderr, prints the paper's figures beside the
measured ones (SR-CDKF beside EKF with ``--estimator both``, on the same seed and
so the same sensor streams), and optionally writes the JSON report and the
paper-style figures. ``--seeds`` flies the scenario once per seed instead and
adds the Monte-Carlo summary (`monte_carlo`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING

from vehicle_sim.files import write_text_atomic
from vehicle_sim.profile_option import add_world_profile_option

if TYPE_CHECKING:
    from vehicle_sim.evaluation.runner import EvalRun
    from vehicle_sim.evaluation.scenarios import EvalScenario

#: Most runs per estimator one --seeds call may ask for (a guard against a mistyped range).
MAX_SEEDS = 1000


def parse_seeds(spec: str) -> tuple[int, ...]:
    """The seeds of a ``--seeds`` SPEC: comma-separated seeds N and inclusive ranges A-B.

    Raises:
        argparse.ArgumentTypeError: a malformed item, a backwards range, a seed
            listed twice, or more than `MAX_SEEDS` seeds (the message names which).
    """
    seeds: list[int] = []
    for part in spec.split(","):
        item = part.strip()
        where = "" if item == spec.strip() else f" in {spec!r}"
        first, dash, last = item.partition("-")
        try:
            lo = int(first)
            hi = int(last) if dash else lo
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{item!r}{where} is not a seed N or a range A-B of seeds >= 0 (e.g. 0-9 or 0,3,7)") from None
        if hi < lo:
            raise argparse.ArgumentTypeError(f"range {item!r}{where} runs backwards (write {hi}-{lo})")
        if len(seeds) + hi - lo + 1 > MAX_SEEDS:
            raise argparse.ArgumentTypeError(f"{spec!r} asks for more than {MAX_SEEDS} seeds")
        seeds.extend(range(lo, hi + 1))
    repeated = [seed for seed, count in Counter(seeds).items() if count > 1]
    if repeated:
        raise argparse.ArgumentTypeError(f"seed {repeated[0]} is listed more than once in {spec!r}")
    return tuple(seeds)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `vehicle-sim eval`."""
    p = sub.add_parser(
        "eval",
        help="fly one of the paper's experiments and score it against the paper",
        description="Fly a scenario headless and print the paper's figures beside ours. SCENARIO is "
        "hover, loop, gps-outage, gps-outage-no-flow, faults, agile, or a path to a .plan / .waypoints "
        "mission or a scenario .toml (see missions/scenarios/). SCENARIO calibration compares the real "
        "logs' vibration, heading scatter and GPS noise with a simulated hover on each world profile.",
    )
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--estimator", choices=("srcdkf", "ekf", "both"), default="srcdkf",
                   help="navigation filter (both: SR-CDKF then EKF on the same seed)")
    p.add_argument("--attitude", choices=("error15", "additive16"), default="error15",
                   help="SR-CDKF attitude mode (the EKF baseline is error15 only)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=0, help="world seed (default 0)")
    seeds.add_argument("--seeds", type=parse_seeds, metavar="SPEC",
                       help="Monte-Carlo: fly once per seed (e.g. 0-9 or 0,3,7; the same seeds for both "
                       "estimators) and add the averaged NEES and the spread over seeds")
    p.add_argument("--duration", type=float, metavar="S", help="cut the run to S simulated seconds")
    p.add_argument("--json", metavar="PATH", help="write the report JSON here (a list of two with both; "
                   "with --seeds an object of the per-seed reports and the monte_carlo summary)")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures into DIR (with --seeds: the averaged NEES only)")
    add_world_profile_option(p)
    p.set_defaults(func=main)


def _write_json(path: Path, payload: object) -> None:
    write_text_atomic(path, json.dumps(payload, indent=2, allow_nan=False) + "\n")


def _fail(message: str) -> int:
    print(f"vehicle-sim eval: error: {message}", file=sys.stderr)
    return 2


def _fly(scenario: EvalScenario, kind: str, mode: str, seed: int, label: str) -> EvalRun:
    """One scored run, with its progress and summary lines on stderr.

    Raises:
        ValueError: a mission or parameter the vehicle refuses.
    """
    from vehicle_sim.evaluation import runner

    def progress(t_s: float) -> None:
        print(f"eval {label}: {t_s:5.0f} / {scenario.duration_s:.0f} s simulated", file=sys.stderr, flush=True)

    run = runner.run(scenario, kind, mode, seed, progress)
    rep = run.report
    print(f"eval {label}: done, {rep['sim_duration_s']:.0f} s simulated in {rep['wall_s']:.1f} s "
          f"({rep['realtime_factor']:.1f}x real time, {rep['exit_reason']})", file=sys.stderr, flush=True)
    return run


def _label(scenario: EvalScenario, kind: str, mode: str) -> str:
    profile = "" if scenario.world_profile == "paper" else f" / {scenario.world_profile}"
    return f"{scenario.name} / {kind}" + ("" if mode == "error15" else f" / {mode}") + profile


def _monte_carlo(args: argparse.Namespace, scenario: EvalScenario, kinds: list[tuple[str, str]]) -> int:
    """The --seeds run: every seed with every estimator, then the per-estimator summaries.

    Only each run's report and NEES series are kept, so memory does not grow
    with the histories of M long flights.
    """
    from vehicle_sim.evaluation import monte_carlo, plots

    seeds: tuple[int, ...] = args.seeds
    print(f"eval {scenario.name}: {scenario.description}; seeds {monte_carlo.seeds_text(seeds)} "
          f"({len(seeds)} runs per estimator)", file=sys.stderr, flush=True)
    series: dict[str, list[monte_carlo.NeesSeries]] = {kind: [] for kind, _ in kinds}
    per_kind: dict[str, list[dict]] = {kind: [] for kind, _ in kinds}
    reports = []
    for i, seed in enumerate(seeds, 1):
        for kind, mode in kinds:
            try:
                run = _fly(scenario, kind, mode, seed, f"{_label(scenario, kind, mode)} / seed {seed} ({i}/{len(seeds)})")
            except ValueError as exc:
                return _fail(str(exc))
            series[kind].append(monte_carlo.nees_series(run.recording))
            per_kind[kind].append(run.report)
            reports.append(run.report)
    summaries = {kind: monte_carlo.summarise(series[kind], per_kind[kind]) for kind, _ in kinds}
    print(monte_carlo.format_table(list(summaries.values()), scenario.name, scenario.description))
    if args.json:
        _write_json(Path(args.json), {"scenario": scenario.name, "seeds": list(seeds), "reports": reports,
                                      "monte_carlo": summaries})
    if args.plots:
        print("eval: with --seeds, --plots draws the averaged NEES only (per-seed figures: --seed N)", file=sys.stderr)
        for kind, mode in kinds:
            path = plots.write_mc_nees(monte_carlo.average(series[kind]), len(seeds),
                                       plots.file_stem(scenario.name, kind, mode), args.plots)
            print(f"eval: wrote {path}" if path else f"eval: no averaged NEES figure for {kind} (under two epochs)",
                  file=sys.stderr)
    return 0


def main(args: argparse.Namespace) -> int:
    """Entry point of `vehicle-sim eval`; returns the exit code (2 on bad input)."""
    from vehicle_sim.evaluation import plots, report, runner, scenarios
    from vehicle_sim.world.config import ConfigError

    if args.scenario == "calibration":
        from vehicle_sim.evaluation import calibration

        return calibration.main(args.world_profile, args.seed, args.json)
    kinds = [("srcdkf", args.attitude), ("ekf", "error15")] if args.estimator == "both" else [
        (args.estimator, args.attitude)]
    try:
        for kind, mode in kinds:
            runner.check_choice(kind, mode)
        scenario = scenarios.resolve(args.scenario).with_profile(args.world_profile)
        if args.duration is not None:
            if not 0.0 < args.duration <= 7200.0:
                return _fail(f"--duration must be in (0, 7200] s, got {args.duration}")
            scenario = scenario.shortened(args.duration)
        if args.plots:
            plots.require_matplotlib()
    except (ConfigError, ValueError, RuntimeError) as exc:
        return _fail(str(exc))
    if args.seeds is not None:
        return _monte_carlo(args, scenario, kinds)
    runs = []
    for kind, mode in kinds:
        label = _label(scenario, kind, mode)
        print(f"eval {label}: {scenario.description}", file=sys.stderr, flush=True)
        try:
            runs.append(_fly(scenario, kind, mode, args.seed, label))
        except ValueError as exc:
            return _fail(str(exc))
    reports = [r.report for r in runs]
    print(report.format_table(reports))
    if args.json:
        _write_json(Path(args.json), reports if len(reports) > 1 else reports[0])
    if args.plots:
        for path in plots.write_plots(runs, args.plots):
            print(f"eval: wrote {path}", file=sys.stderr)
    return 0
