"""`--plots DIR`: the replay against the onboard estimate, and the test ratios per source.

The only matplotlib importer of the replay; it is an optional dependency
(``pip install groundnav[plots]``), imported when plots are asked for. Figures
are built with the object API (no pyplot state), one PNG each, named after the
log so the next replay does not overwrite them: ``<log>_attitude.png``,
``<log>_position.png``, ``<log>_velocity.png``, ``<log>_test_ratios.png``. Time
runs from the log's first sample; the SR-CDKF is drawn over the EKF; a test-ratio
panel is drawn only for a source that was fused or rejected at least once.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vehicle_sim.replay.logdata import LogData, interp_columns
from vehicle_sim.replay.metrics import yaw_rad
from vehicle_sim.replay.run import AID_SOURCES, ReplayResult

INSTALL_HINT = "plots need matplotlib: pip install groundnav[plots]"
TIME_LABEL = "time from the start of the log (s)"
#: Drawing order: the paper's filter on top of the baseline.
_ZORDER = {"srcdkf": 3, "ekf": 2}


class PlotsUnavailable(Exception):
    """matplotlib is not installed; the message says how to install it."""


def _euler_deg(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return np.degrees(np.column_stack([roll, pitch, yaw_rad(q)]))


def write_plots(directory: str | Path, log: LogData, results: Sequence[ReplayResult]) -> list[Path]:
    """Draw the replay figures into `directory` (created if needed).

    Args:
        directory: output folder.
        log: the log (for the onboard estimate, the time origin and the file names).
        results: one replay per estimator.

    Returns:
        The PNG files written, ``<log stem>_<figure>.png``.

    Raises:
        PlotsUnavailable: matplotlib is missing.
        OSError: the folder or a file cannot be written.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(log.path).stem
    written = []
    for name, fig in figures(log, results):
        fig.tight_layout()
        path = out / f"{stem}_{name}"
        fig.savefig(path, dpi=110)
        written.append(path)
    return written


def figures(log: LogData, results: Sequence[ReplayResult]) -> list[tuple[str, object]]:
    """The replay figures as (file name, matplotlib Figure), not yet saved.

    Raises:
        PlotsUnavailable: matplotlib is missing.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotsUnavailable(INSTALL_HINT) from None

    t0 = log.samples[0].t_s if log.samples else log.imu_span_s[0]
    ob = log.onboard
    made = []

    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 1, sharex=True)
    ob_euler = _euler_deg(ob.q_wxyz) if not ob.empty else None
    for i, label in enumerate(("roll", "pitch", "yaw")):
        ax = axes[i]
        if ob_euler is not None:
            ax.plot(ob.t_s - t0, ob_euler[:, i], "k-", lw=1.2, label=f"onboard ({ob.source})")
        for r in results:
            ax.plot(r.t_s - t0, _euler_deg(r.q_wxyz)[:, i], lw=0.9, label=f"{r.estimator} {r.attitude}",
                    zorder=_ZORDER.get(r.estimator, 2))
        ax.set_ylabel(f"{label} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(TIME_LABEL)
    made.append(("attitude.png", fig))

    for name, attr, labels, unit in (
        ("position.png", "pos_ned_m", ("north", "east", "down"), "m"),
        ("velocity.png", "vel_ned_mps", ("v north", "v east", "v down"), "m/s"),
    ):
        fig = Figure(figsize=(10, 8))
        axes = fig.subplots(3, 1, sharex=True)
        ref = getattr(ob, attr)
        for i, label in enumerate(labels):
            ax = axes[i]
            if not ob.empty:
                ax.plot(ob.t_s - t0, ref[:, i], "k-", lw=1.2, label="onboard")
            for r in results:
                values = getattr(r, attr)[:, i]
                shift, note = 0.0, ""
                if attr == "pos_ned_m" and not ob.empty:
                    # the two origins differ: draw with the mean offset removed, as the metric does
                    d = values - interp_columns(r.t_s, ob.t_s, ref[:, i:i + 1])[:, 0]
                    if np.isfinite(d).any():
                        shift = float(np.nanmean(d))
                        note = f" (offset {shift:+.2f} {unit} removed)"
                ax.plot(r.t_s - t0, values - shift, lw=0.9, label=f"{r.estimator}{note}",
                        zorder=_ZORDER.get(r.estimator, 2))
            ax.set_ylabel(f"{label} ({unit})")
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=7)
        axes[-1].set_xlabel(TIME_LABEL)
        made.append((name, fig))

    sources = [src for src in AID_SOURCES if any(r.events[src].t_s.size for r in results)]
    if sources:
        fig = Figure(figsize=(10, 2.0 * len(sources) + 0.6))
        axes = np.atleast_1d(fig.subplots(len(sources), 1, sharex=True, squeeze=False)[:, 0])
        for ax, src in zip(axes, sources):
            for r in results:
                ev = r.events[src]
                if ev.t_s.size:
                    srcdkf = r.estimator == "srcdkf"
                    # small solid dots over larger hollow rings, so neither hides the other
                    ax.plot(ev.t_s - t0, ev.test_ratio, "." if srcdkf else "o", ms=2.5 if srcdkf else 4,
                            mfc=None if srcdkf else "none", mew=0.6, alpha=1.0 if srcdkf else 0.6,
                            label=r.estimator, zorder=_ZORDER.get(r.estimator, 2))
            ax.axhline(1.0, color="r", lw=0.8)
            ax.axhline(0.5, color="orange", lw=0.6, ls="--")
            ax.set_ylabel(f"{src}\ntest ratio")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=7)
        axes[-1].set_xlabel(TIME_LABEL)
        made.append(("test_ratios.png", fig))
    return made
