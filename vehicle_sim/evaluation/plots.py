"""PNG figures like the paper's, from eval runs (matplotlib, imported here only).

One set per run, named ``<scenario>_<estimator>_<figure>.png``:

- ``hover_position`` / ``hover_velocity``: position about the hover point and
  velocity against time, navigation solution and truth (paper figs. 8-9);
- ``hover_scatter``: horizontal deviation scatter with its 1-sigma ellipse (fig. 10);
- ``track``: flown track against the planned route with acceptance circles (fig. 11);
- ``track_deviation``: distance from the planned route against time (fig. 12);
- ``estimation_error``: per-axis error of position, velocity and attitude with
  the filter's own 3-sigma bounds;
- ``mc_nees`` (``--seeds`` only, instead of the per-run set): the NEES averaged
  over the runs against time, whole error and per block, inside its 95 % band.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vehicle_sim.autopilot.mission import MavCmd
from vehicle_sim.evaluation import metrics, monte_carlo
from vehicle_sim.evaluation.report import (
    HOVER_SETTLE_S,
    ROUTE_COMMANDS,
    estimation_errors,
    in_air_mask,
    mission_track,
    truth_in_estimator_frame,
)
from vehicle_sim.evaluation.runner import EvalRun

INSTALL_HINT = "plots need matplotlib: pip install 'groundnav[plots]'"
_AXES = ("north", "east", "down")


def require_matplotlib() -> None:
    """Raise RuntimeError with the install hint when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise RuntimeError(INSTALL_HINT) from None


def _figure(rows: int, cols: int, size: tuple[float, float]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    return path


def _ellipse_xy(points_en: np.ndarray, n_sigma: float = 1.0) -> np.ndarray:
    """The n-sigma ellipse of 2-D points about the origin (second moment), (100, 2)."""
    c = points_en.T @ points_en / max(len(points_en), 1)
    w, v = np.linalg.eigh(c)
    a = np.linspace(0.0, 2 * np.pi, 100)
    circle = np.column_stack([np.cos(a), np.sin(a)]) * (n_sigma * np.sqrt(np.maximum(w, 0.0)))
    return circle @ v.T


def _hover(run: EvalRun, stem: str, out: Path) -> list[Path]:
    r = run.result
    sp = r.setpoints.pos_sp_ned_m
    mask = metrics.hold_mask(r.t_s, sp, in_air_mask(r), HOVER_SETTLE_S)
    if np.count_nonzero(mask) < 2:
        return []
    t = r.t_s
    nav = r.estimate.pos_ned_m - sp
    true = truth_in_estimator_frame(r.truth.pos_ned_m, run.recording.origin_offset_ned_m) - sp
    t0, t1 = t[mask][0], t[mask][-1]
    paths = []
    for kind, a_nav, a_true, unit in (
        ("position", nav, true, "m"),
        ("velocity", r.estimate.vel_ned_mps, r.truth.vel_ned_mps, "m/s"),
    ):
        fig, axes = _figure(3, 1, (9, 7))
        for i, name in enumerate(_AXES):
            ax = axes[i, 0]
            ax.plot(t[mask], a_nav[mask, i], lw=0.8, label="navigation solution")
            ax.plot(t[mask], a_true[mask, i], lw=0.8, alpha=0.7, label="truth")
            ax.set_ylabel(f"{name} ({unit})")
            ax.grid(alpha=0.3)
            ax.set_xlim(t0, t1)
        axes[0, 0].legend(loc="upper right", fontsize=8)
        axes[2, 0].set_xlabel("time (s)")
        what = "about the hover point" if kind == "position" else ""
        fig.suptitle(f"{run.scenario.name}, {run.report['estimator']}: hover {kind} {what} (cf. paper fig. {8 if kind == 'position' else 9})")
        paths.append(_save(fig, out / f"{stem}_hover_{kind}.png"))
    fig, axes = _figure(1, 1, (6.5, 6))
    ax = axes[0, 0]
    for pts, label, colour in ((true[mask][:, [1, 0]], "truth", "tab:orange"), (nav[mask][:, [1, 0]], "navigation solution", "tab:blue")):
        ax.scatter(pts[:, 0], pts[:, 1], s=2, alpha=0.3, color=colour, label=label)
        e = _ellipse_xy(pts)
        ax.plot(e[:, 0], e[:, 1], color=colour, lw=1.5, label=f"{label} 1σ")
    ax.plot(0, 0, "k+", ms=12)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{run.scenario.name}, {run.report['estimator']}: horizontal error scatter (cf. fig. 10)")
    paths.append(_save(fig, out / f"{stem}_hover_scatter.png"))
    return paths


def _track(run: EvalRun, stem: str, out: Path) -> list[Path]:
    r = run.result
    track = mission_track(r)
    if track is None or len(track.route_ne_m) < 2 or np.count_nonzero(track.mask) < 2:
        return []
    from matplotlib.patches import Circle

    true = truth_in_estimator_frame(r.truth.pos_ned_m, run.recording.origin_offset_ned_m)
    air = in_air_mask(r)
    # The estimator's frame starts at its first GPS fix, which carries the GPS bias (the loop's
    # square spanned north -2.6...27.4): plot about home, the launch point the plan is drawn
    # from (the world's origin, at -offset in the estimator's frame), and say so on the axes.
    origin_ne = -np.asarray(run.recording.origin_offset_ned_m, float)[:2]
    route = track.route_ne_m - origin_ne
    fig, axes = _figure(1, 1, (7, 7))
    ax = axes[0, 0]
    ax.plot(route[:, 1], route[:, 0], "k--", lw=1, label="planned route")
    default_radius_m = float(run.scenario.params.get("NAV_ACC_RAD", 3.0))
    for it in r.mission:
        n, e = r.mission_ned_m[it.seq, :2] - origin_ne
        if it.command in ROUTE_COMMANDS and np.isfinite(n) and np.isfinite(e):
            radius = it.param2 if it.command == MavCmd.NAV_WAYPOINT and it.param2 > 0 else default_radius_m
            ax.add_patch(Circle((e, n), radius, fill=False, color="grey", lw=0.8))
    est_ne = r.estimate.pos_ned_m[air, :2] - origin_ne
    true_ne = true[air, :2] - origin_ne
    ax.plot(est_ne[:, 1], est_ne[:, 0], lw=1, label="navigation solution")
    ax.plot(true_ne[:, 1], true_ne[:, 0], lw=1, alpha=0.8, label="truth")
    ax.plot(0, 0, "k^", ms=8, label="home (origin)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{run.scenario.name}, {run.report['estimator']}: flown track vs plan (cf. fig. 11)")
    paths = [_save(fig, out / f"{stem}_track.png")]
    m = track.mask
    fig, axes = _figure(1, 1, (9, 4))
    ax = axes[0, 0]
    ax.plot(r.t_s[m], metrics.distance_to_polyline(r.estimate.pos_ned_m[m, :2], route), lw=1, label="navigation solution")
    ax.plot(r.t_s[m], metrics.distance_to_polyline(true[m, :2], route), lw=1, alpha=0.8, label="truth")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("deviation from route (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{run.scenario.name}, {run.report['estimator']}: track deviation (cf. fig. 12)")
    paths.append(_save(fig, out / f"{stem}_track_deviation.png"))
    return paths


def _estimation(run: EvalRun, stem: str, out: Path) -> list[Path]:
    e = estimation_errors(run.recording)
    if len(e.t_s) < 2:
        return []
    sd = np.sqrt(np.maximum(np.diagonal(e.P15, axis1=1, axis2=2), 0.0))
    groups = (
        ("position (m)", -e.err15[:, 0:3], sd[:, 0:3], _AXES),
        ("velocity (m/s)", -e.err15[:, 3:6], sd[:, 3:6], _AXES),
        ("attitude (deg)", -np.degrees(e.err15[:, 6:9]), np.degrees(sd[:, 6:9]), ("body x", "body y", "body z")),
    )
    fig, axes = _figure(3, 3, (13, 8))
    for row, (label, err, s, names) in enumerate(groups):
        for col in range(3):
            ax = axes[row, col]
            ax.fill_between(e.t_s, -3 * s[:, col], 3 * s[:, col], color="grey", alpha=0.25, lw=0, label="±3σ (filter)")
            ax.plot(e.t_s, err[:, col], lw=0.7, label="estimate − truth")
            ax.set_title(f"{label}: {names[col]}", fontsize=9)
            ax.grid(alpha=0.3)
            if row == 2:
                ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{run.scenario.name}, {run.report['estimator']}: estimation error with the filter's 3σ bounds")
    return [_save(fig, out / f"{stem}_estimation_error.png")]


def file_stem(scenario: str, estimator: str, attitude_mode: str) -> str:
    """The file-name prefix of one estimator's figures: ``<scenario>_<estimator>[_<mode>]``."""
    return f"{scenario}_{estimator}" + ("" if attitude_mode == "error15" else f"_{attitude_mode}")


def write_mc_nees(avg: monte_carlo.NeesSeries, runs: int, name: str, out_dir: str | Path) -> Path | None:
    """Write ``<name>_mc_nees.png``: the averaged NEES against time with its M-run 95 % band.

    Args:
        avg: the NEES averaged over the runs (`monte_carlo.average`).
        runs: M, the number of runs averaged (sets the band).
        name: the file-name prefix (`file_stem`), also the title.
        out_dir: where to write.

    Returns:
        The file written, None with fewer than two epochs.

    Raises:
        RuntimeError: matplotlib is not installed (the message says how to install it).
    """
    require_matplotlib()
    if len(avg.t_s) < 2:
        return None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    panels = [(f"{monte_carlo.FULL_DOF} states", avg.full, monte_carlo.FULL_DOF)]
    panels += [(block, avg.blocks[block], monte_carlo.BLOCK_DOF) for block in monte_carlo.BLOCKS]
    fig, axes = _figure(len(panels), 1, (9, 9))
    for ax, (label, nees, dof) in zip(axes[:, 0], panels):
        lo, hi = monte_carlo.mc_band(runs, dof)
        inside = monte_carlo.band_fraction(nees, (lo, hi))
        ax.axhspan(lo, hi, color="grey", alpha=0.25, lw=0, label=f"95 % band [{lo:.2f}, {hi:.2f}]")
        ax.axhline(dof, color="k", lw=0.8, ls="--", label=f"{dof} (consistent)")
        ax.plot(avg.t_s, nees, lw=0.8, label=f"averaged NEES ({inside:.0%} of epochs inside)")
        ax.set_yscale("log")
        ax.set_ylabel(f"NEES, {label}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{name}: NEES averaged over {runs} runs")
    return _save(fig, out / f"{name}_mc_nees.png")


def write_plots(runs: list[EvalRun], out_dir: str | Path) -> list[Path]:
    """Write every figure that applies to each run.

    Returns:
        The files written.

    Raises:
        RuntimeError: matplotlib is not installed (the message says how to install it).
    """
    require_matplotlib()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for run in runs:
        name = file_stem(run.scenario.name, run.report["estimator"], run.report["attitude_mode"])
        paths += _hover(run, name, out) if run.report["hover"] is not None else []
        paths += _track(run, name, out)
        paths += _estimation(run, name, out)
    return paths
