"""`--plots DIR`: the replay against the onboard estimate, and the test ratios per source.

The only matplotlib importer of the replay; it is an optional dependency
(``pip install groundnav[plots]``), imported when plots are asked for. Figures
are built with the object API (no pyplot state), one PNG each:
``attitude.png``, ``position.png``, ``velocity.png``, ``test_ratios.png``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vehicle_sim.replay.logdata import LogData, interp_columns
from vehicle_sim.replay.metrics import yaw_rad
from vehicle_sim.replay.run import AID_SOURCES, ReplayResult

INSTALL_HINT = "plots need matplotlib: pip install groundnav[plots]"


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
        log: the log (for the onboard estimate and the time origin).
        results: one replay per estimator.

    Returns:
        The PNG files written.

    Raises:
        PlotsUnavailable: matplotlib is missing.
        OSError: the folder or a file cannot be written.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise PlotsUnavailable(INSTALL_HINT) from None

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    t0 = log.imu_span_s[0]
    ob = log.onboard
    written = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        written.append(path)

    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 1, sharex=True)
    ob_euler = _euler_deg(ob.q_wxyz) if not ob.empty else None
    for i, label in enumerate(("roll", "pitch", "yaw")):
        ax = axes[i]
        if ob_euler is not None:
            ax.plot(ob.t_s - t0, ob_euler[:, i], "k-", lw=1.2, label=f"onboard ({ob.source})")
        for r in results:
            ax.plot(r.t_s - t0, _euler_deg(r.q_wxyz)[:, i], lw=0.9, label=f"{r.estimator} {r.attitude}")
        ax.set_ylabel(f"{label} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(f"time since {t0:.3f} s (s)")
    save(fig, "attitude.png")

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
                ax.plot(r.t_s - t0, values - shift, lw=0.9, label=f"{r.estimator}{note}")
            ax.set_ylabel(f"{label} ({unit})")
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=7)
        axes[-1].set_xlabel(f"time since {t0:.3f} s (s)")
        save(fig, name)

    fig = Figure(figsize=(10, 2.0 * len(AID_SOURCES)))
    axes = fig.subplots(len(AID_SOURCES), 1, sharex=True)
    for ax, src in zip(axes, AID_SOURCES):
        for r in results:
            ev = r.events[src]
            if ev.t_s.size:
                ax.plot(ev.t_s - t0, ev.test_ratio, ".", ms=2, label=f"{r.estimator}")
        ax.axhline(1.0, color="r", lw=0.8)
        ax.axhline(0.5, color="orange", lw=0.6, ls="--")
        ax.set_ylabel(f"{src}\ntest ratio")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel(f"time since {t0:.3f} s (s)")
    save(fig, "test_ratios.png")
    return written
