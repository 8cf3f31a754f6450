"""The task a worker runs: fly one campaign run with every estimator and return its rows.

A row is the run's ``vehicle-sim eval`` report flattened to one level
(``estimation.position_rmse_m.n``), the sampled parameters (``param.NAME``),
``run``, ``error`` (None, or why the flight failed) and the run's NEES at
`NEES_PERIOD_S` (``nees.*`` lists, for the Monte-Carlo average): a few
kilobytes, never the histories (`fly_with_histories` adds them, for
``--histories``). Both estimators fly the same world seed, so
they see the same sensor noise and bias draws (as ``eval --estimator both``).
The first flight in a worker process also warms its numba kernels, untimed
(`runner.run`).
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.campaign import histories
from vehicle_sim.campaign.spec import RunSpec
from vehicle_sim.evaluation import monte_carlo, runner

#: Spacing of the stored NEES epochs, s (the recorder's 25 Hz thinned: 20 kB per 9-minute flight).
NEES_PERIOD_S = 1.0
#: Axis names of three-element report figures: attitude is roll/pitch/yaw, everything else N/E/D.
_NED = ("n", "e", "d")
_RPY = ("roll", "pitch", "yaw")


def flatten(report: dict, prefix: str = "") -> dict[str, object]:
    """One level of dotted keys; three-element lists become per-axis keys (see `_NED`)."""
    out: dict[str, object] = {}
    for key, value in report.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out |= flatten(value, f"{name}.")
        elif isinstance(value, list):
            axes = (_RPY if "attitude" in key else _NED) if len(value) == 3 else tuple(map(str, range(len(value))))
            out |= {f"{name}.{axis}": v for axis, v in zip(axes, value)}
        else:
            out[name] = value
    return out


def base_row(spec: RunSpec, estimator: str, attitude_mode: str) -> dict[str, object]:
    """The columns every row of a run has, a failed one too."""
    return {"run": spec.run, "estimator": estimator, "attitude_mode": attitude_mode, "seed": spec.seed} | {
        f"param.{name}": value for name, value in spec.params}


def nees_columns(series: monte_carlo.NeesSeries) -> dict[str, list[float]]:
    """The NEES of one flight thinned to `NEES_PERIOD_S`, as list columns."""
    t = series.t_s
    stride = max(1, round(NEES_PERIOD_S / float(np.median(np.diff(t))))) if len(t) > 1 else 1
    cols = {"nees.t_s": t, "nees.full": series.full} | {f"nees.{k}": v for k, v in series.blocks.items()}
    return {k: v[::stride].tolist() for k, v in cols.items()}


def fly(spec: RunSpec) -> list[dict[str, object]]:
    """Fly `spec` once per estimator; a flight that raises becomes a row with its error."""
    return _fly(spec, keep_histories=False)[0]


def fly_with_histories(spec: RunSpec) -> tuple[list[dict[str, object]], dict[str, histories.Arrays]]:
    """`fly`, and each flown estimator's closed-loop histories (`histories.arrays`), by estimator."""
    return _fly(spec, keep_histories=True)


def _fly(spec: RunSpec, keep_histories: bool) -> tuple[list[dict[str, object]], dict[str, histories.Arrays]]:
    rows, kept = [], {}
    for estimator, mode in spec.estimators:
        row = base_row(spec, estimator, mode)
        try:
            run = runner.run(spec.scenario, estimator, mode, spec.seed, world_config=spec.world_config)
        except Exception as exc:  # noqa: BLE001 - one bad flight must not lose the campaign
            rows.append(row | {"error": f"{type(exc).__name__}: {exc}"})
            continue
        rows.append(row | flatten(run.report) | {"error": None} | nees_columns(monte_carlo.nees_series(run.recording)))
        if keep_histories:
            kept[estimator] = histories.arrays(run.result)
    return rows, kept
