"""``DIR/runs.parquet``: the campaign's rows, rewritten whole (temp file, then rename) as results arrive.

Rewriting rather than appending keeps the file valid at every instant, so a
crash or Ctrl-C loses only the runs still in flight, and a few thousand small
rows rewrite in milliseconds. The file's metadata names the campaign (its
file's digest and seed), so ``--resume`` refuses another campaign's results.
Columns are the union of every row's keys (a failed row has only its
parameters and ``error``), in first-seen order with ``run`` and ``estimator``
first.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from vehicle_sim.campaign.spec import Campaign

RUNS_FILE = "runs.parquet"
#: Schema metadata key holding the campaign identity.
_META_KEY = b"vehicle_sim.campaign"
#: Columns that may differ between two flights of one campaign (the machine's speed, not the flight).
TIMING_PREFIXES = ("wall_s", "realtime_factor", "estimator_cost_us")


def is_timing(column: str) -> bool:
    """True for the columns allowed to differ between two runs of one campaign."""
    return column.startswith(TIMING_PREFIXES) or "_cpu" in column


class ResultsError(Exception):
    """The output directory holds results that do not fit this call (the message says what to do)."""


def _identity(campaign: Campaign) -> dict[str, object]:
    return {"name": campaign.name, "source": campaign.source, "digest": campaign.digest, "seed": campaign.seed}


def _table(rows: Sequence[dict], campaign: Campaign) -> pa.Table:
    columns: dict[str, None] = {"run": None, "estimator": None}
    for row in rows:
        columns |= dict.fromkeys(row)
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    return table.replace_schema_metadata({_META_KEY: json.dumps(_identity(campaign)).encode()})


class ResultStore:
    """The rows of one campaign's output directory.

    Args:
        out_dir: the directory (created if missing).
        campaign: the campaign the rows belong to.
        resume: keep the rows already there (else an existing table is an error).

    Raises:
        ResultsError: a table exists without `resume`, is unreadable, or belongs to another campaign.
    """

    def __init__(self, out_dir: str | Path, campaign: Campaign, resume: bool) -> None:
        self.path = Path(out_dir) / RUNS_FILE
        self.campaign = campaign
        self.rows: list[dict] = []
        if self.path.exists():
            if not resume:
                raise ResultsError(f"{self.path} already holds results: add --resume to finish that campaign, "
                                   "or choose another --out")
            try:
                table = pq.read_table(self.path)
            except (OSError, pa.ArrowException) as exc:
                raise ResultsError(f"{self.path}: cannot read: {exc}") from None
            meta = json.loads((table.schema.metadata or {}).get(_META_KEY, b"{}"))
            mine = _identity(campaign)
            if meta.get("digest") != mine["digest"]:
                raise ResultsError(f"{self.path} holds results of campaign {meta.get('source', '?')!r} "
                                   f"(another file or an edited one): --resume needs the same campaign file")
            self.rows = table.to_pylist()
            done = self.done()
            self.rows = [row for row in self.rows if int(row["run"]) in done]
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def done(self) -> set[int]:
        """The runs with a row for every estimator (failed rows count: a rerun would fail the same way)."""
        seen: dict[int, set[str]] = {}
        for row in self.rows:
            seen.setdefault(int(row["run"]), set()).add(str(row["estimator"]))
        want = {kind for kind, _ in self.campaign.estimators}
        return {run for run, kinds in seen.items() if want <= kinds}

    def add(self, rows: Iterable[dict]) -> None:
        """Keep `rows` (call `flush` to write them)."""
        self.rows.extend(rows)

    def flush(self) -> None:
        """Write every row to ``runs.parquet`` atomically."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        pq.write_table(_table(self.rows, self.campaign), tmp)
        tmp.replace(self.path)
