"""``--log FILE.csv``: the estimate next to the autopilot's, one row per IMU sample.

The header is `vehicle-sim replay`'s (`replay.report.csv_header`) followed by
the autopilot's columns (`reference.AP_COLUMNS`). Positions are about the
autopilot's local origin once it has said it (so ``n_m`` compares with
``ap_n_m``), about the filter's own before. The file is written to a temporary
name and renamed on `close`, so a crash never leaves half a log under the name.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from vehicle_sim.companion.reference import AP_COLUMNS
from vehicle_sim.files import atomic_writer
from vehicle_sim.replay.report import ROW_FORMAT, csv_header
from vehicle_sim.replay.run import AID_SOURCES, FLAGS_PERIOD_S

_AP_FORMAT = ",".join(["%.8f"] * 4 + ["%.4f"] * 6 + ["%.0f"] + ["%.4f"] * 2)
_FLUSH_ROWS = 1024


class CsvLog:
    """Rows of a pipeline's estimate; call `row` after each IMU sample (``Pipeline.on_imu``)."""

    def __init__(self, path: str | Path) -> None:
        self._ctx = atomic_writer(path, newline="")
        self._f = self._ctx.__enter__()
        self._f.write(csv_header() + "," + ",".join(AP_COLUMNS) + "\n")
        self._row_format = ROW_FORMAT.rstrip("\n") + "," + _AP_FORMAT + "\n"
        self._rows: list[tuple] = []
        self._flags = 0
        self._next_flags_t = -math.inf
        self.rows = 0

    def row(self, p) -> None:
        """Record the pipeline's estimate now."""
        est = p.est
        nan = math.nan
        if not est.aligned:
            values = [p.t_s] + [nan] * 10 + [0, 0, 0, 0, 0, nan, nan] + [nan] * (2 * len(AID_SOURCES))
        else:
            s = est.solution()
            if p.t_s >= self._next_flags_t:
                self._flags = est.status().flags
                self._next_flags_t = p.t_s + FLAGS_PERIOD_S
            offset = p.position_offset_m()
            pos = s.pos_ned_m if offset is None else s.pos_ned_m + offset
            n, e = (pos[0], pos[1]) if s.pos_horiz_valid else (nan, nan)
            d = pos[2] if s.pos_vert_valid else nan
            vel = s.vel_ned_mps if s.velocity_valid else (nan, nan, nan)
            aid = []
            for name in AID_SOURCES:
                a = est.aid[name]
                seen = a.fused or a.rejected
                aid += [a.max_ratio, 1.0 if a.fused else 0.0] if seen else [nan, nan]
            values = [p.t_s, *s.q_wxyz, n, e, d, *vel, self._flags, s.attitude_valid, s.velocity_valid,
                      s.pos_horiz_valid, s.pos_vert_valid, s.pos_horiz_accuracy_m, s.pos_vert_accuracy_m, *aid]
        values += p.ap.values.tolist()
        self._rows.append(tuple(v if isinstance(v, (int, bool)) or math.isfinite(v) else nan for v in values))
        self.rows += 1
        if len(self._rows) >= _FLUSH_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._rows:
            self._f.write(self._row_format * len(self._rows) % tuple(np.array(self._rows).ravel().tolist()))
            self._rows = []

    def close(self) -> None:
        """Write what is left and put the file in place."""
        self._flush()
        self._ctx.__exit__(None, None, None)
