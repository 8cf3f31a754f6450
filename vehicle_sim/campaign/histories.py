"""``DIR/histories/``: a run's closed-loop histories, one compressed ``.npz`` per run and estimator.

Only with ``vehicle-sim campaign --histories``: a task normally returns its
small rows alone. The arrays are the `SimResult`'s (truth, estimate, setpoints
and every aiding source at the log rate), named ``truth.pos_ned_m``,
``aid.gps_p.test_ratio`` and so on, so ``np.load(path)["truth.pos_ned_m"]`` is
the run's true position. The driver writes them (temp file, then rename)
before the run's rows, so a run with rows has its files; ``--resume
--histories`` flies again, for its files alone, a run recorded without them.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from vehicle_sim.simulate import SimResult

HISTORIES_DIR = "histories"

Arrays = dict[str, np.ndarray]


def arrays(result: SimResult) -> Arrays:
    """Every per-sample array of `result`, by dotted name (events and final state are in the row)."""
    out: Arrays = {"t_s": result.t_s, "nav_origin_ned_m": result.nav_origin_ned_m,
                   "mission_ned_m": result.mission_ned_m}  # fmt: skip
    for group in ("truth", "estimate", "setpoints"):
        history = getattr(result, group)
        out |= {f"{group}.{f.name}": getattr(history, f.name) for f in dataclasses.fields(history)}
    for aid in result.aid:
        out |= {f"aid.{aid.source}.{f.name}": getattr(aid, f.name) for f in dataclasses.fields(aid) if f.name != "source"}
    return {name: np.asarray(value) for name, value in out.items()}


def path(out_dir: str | Path, run: int, estimator: str) -> Path:
    """``DIR/histories/run-000012-srcdkf.npz``."""
    return Path(out_dir) / HISTORIES_DIR / f"run-{run:06d}-{estimator}.npz"


def write(out_dir: str | Path, run: int, estimator: str, data: Arrays) -> Path:
    """Write one run's histories atomically (a crash leaves no half file under the final name)."""
    target = path(out_dir, run, estimator)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.stem}.{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, **data)
    tmp.replace(target)
    return target


def missing(out_dir: str | Path, rows: Iterable[dict]) -> set[int]:
    """The runs with a flown row (no error) whose histories file is not there."""
    return {int(r["run"]) for r in rows if r.get("error") is None and not path(out_dir, int(r["run"]), str(r["estimator"])).exists()}
