"""Fly a campaign on Dask: a LocalCluster by default, or the user's running cluster.

The driver samples every run itself (`Campaign.run_spec`, a pure function of
the file and the run index), submits one task per missing run, and writes the
rows as they arrive (`ResultStore`). Dask reschedules the tasks of a worker
that dies; a task that still fails (Dask gives up after
``distributed.scheduler.allowed-failures`` lost workers) becomes rows with its
error. Ctrl-C keeps every finished run; ``resume`` then flies only the rest.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import logging
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from vehicle_sim.campaign import histories, plots, summary, task
from vehicle_sim.campaign.progress import Progress
from vehicle_sim.campaign.results import ResultStore
from vehicle_sim.campaign.spec import Campaign, RunSpec
from vehicle_sim.world.config import ConfigError

SUMMARY_FILE = "summary.json"
#: Seconds to wait for a --scheduler to answer.
CONNECT_TIMEOUT_S = 20.0


class EngineError(Exception):
    """The cluster could not be started or reached (the message says which)."""


@dataclass(frozen=True, slots=True)
class Outcome:
    """What one call did.

    Attributes:
        submitted: the runs it sent to workers, in submission order.
        failed: how many of its runs ended as error rows.
        interrupted: True when Ctrl-C stopped it before every run finished.
        summary: the summary written (None when interrupted).
        written: the files written.
    """

    submitted: tuple[int, ...]
    failed: int
    interrupted: bool
    summary: dict | None
    written: tuple[Path, ...]


def _say(message: str) -> None:
    print(f"campaign: {message}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def client_for(scheduler: str | None, workers: int | None) -> Iterator[object]:
    """A Dask client: of `scheduler`, or of a LocalCluster of `workers` single-threaded processes on localhost.

    Raises:
        EngineError: the scheduler does not answer, or the cluster cannot start.
    """
    from distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise EngineError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def local_cluster(workers: int | None) -> object:
    """A LocalCluster of `workers` (None: one per core) single-threaded worker processes, on localhost only.

    Raises:
        EngineError: it cannot start.
    """
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    try:
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    except (OSError, RuntimeError) as exc:
        raise EngineError(f"cannot start a local Dask cluster of {n} workers: {exc}") from None


def _dashboard(client: object) -> str:
    """The dashboard's address; its live plots need bokeh where the scheduler runs (not a dependency)."""
    if "dashboard" not in client.scheduler_info().get("services", {}):
        return "none"
    hint = "" if importlib.util.find_spec("bokeh") else " (its plots need bokeh: pip install bokeh)"
    return client.dashboard_link + hint


def _error_rows(campaign: Campaign, run: int, spec: RunSpec | None, error: str) -> list[dict]:
    """The rows of a run that did not fly: its parameters when it was sampled, and why."""
    return [(task.base_row(spec, kind, mode) if spec else {"run": run, "estimator": kind, "attitude_mode": mode})
            | {"error": error} for kind, mode in campaign.estimators]


def _fly_all(client: object, campaign: Campaign, specs: dict[int, RunSpec], store: ResultStore, progress: Progress,
             submitted: list[int], on_result: Callable[[int], None] | None, keep_histories: bool = False) -> None:
    """Submit every spec and record each run as it finishes (one write per batch of finished runs).

    With `keep_histories` each run's histories files are written before its rows; a
    run already recorded (flown again for its histories) keeps its rows.
    """
    from distributed import as_completed

    _say(f"scheduler {client.scheduler.address}, {len(client.scheduler_info()['workers'])} workers; "
         f"dashboard: {_dashboard(client)}")
    fly, suffix = (task.fly_with_histories, "-histories") if keep_histories else (task.fly, "")
    recorded = store.done()
    futures = {}
    for i, spec in specs.items():
        futures[client.submit(fly, spec, key=f"campaign-{campaign.digest[:12]}-run-{i}{suffix}", pure=False)] = i
        submitted.append(i)
    try:
        for batch in as_completed(list(futures), with_results=True, raise_errors=False).batches():
            for future, result in batch:
                i = futures.pop(future)
                if future.status == "error":
                    rows = _error_rows(campaign, i, specs[i], f"{type(result).__name__}: {result}")
                elif keep_histories:
                    rows, kept = result
                    for estimator, data in kept.items():
                        histories.write(store.path.parent, i, estimator, data)
                else:
                    rows = result
                bad = any(r.get("error") is not None for r in rows)
                if i not in recorded:
                    store.add(rows)
                progress.update(done=not bad, failed=bad)
                if on_result:
                    on_result(i)
            store.flush()
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise


def run_campaign(
    campaign: Campaign,
    runs: int,
    out_dir: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    plots_wanted: bool = True,
    on_result: Callable[[int], None] | None = None,
    keep_histories: bool = False,
) -> Outcome:
    """Fly runs 0..runs-1 of `campaign` not yet in `out_dir`, then write the summary and figures.

    Args:
        campaign: the loaded file.
        runs: how many runs the campaign has (0..runs-1).
        out_dir: where ``runs.parquet``, ``summary.json`` and the PNGs go.
        scheduler: a running Dask scheduler's address (None: a LocalCluster).
        workers: LocalCluster worker processes (None: one per core).
        resume: keep the rows already in `out_dir` and fly only the missing runs.
        plots_wanted: draw the PNGs (needs matplotlib).
        on_result: called with each finished run's index (tests interrupt through it).
        keep_histories: also write each run's histories to ``out_dir/histories/``
            (`histories`); with `resume`, runs recorded without them are flown again for them.

    Raises:
        ResultsError: `out_dir` holds results that do not fit (see `ResultStore`).
        EngineError: the cluster could not be started or reached.
    """
    out = Path(out_dir)
    store = ResultStore(out, campaign, resume)
    done = store.done()
    refly = histories.missing(out, store.rows) & done if keep_histories else set()
    todo = [i for i in range(runs) if i not in done or i in refly]
    _say(f"{campaign.name}: {runs} runs, {len(done)} already in {store.path}, {len(todo)} to fly "
         f"({' and '.join(k for k, _ in campaign.estimators)} on each)"
         + (f"; {len(refly)} of them for their histories only" if refly else ""))
    unsampled = 0
    specs: dict[int, RunSpec] = {}
    for i in todo:
        try:
            specs[i] = campaign.run_spec(i)
        except ConfigError as exc:
            store.add(_error_rows(campaign, i, None, f"ConfigError: {exc}"))
            unsampled += 1
    progress = Progress(len(todo), f"campaign {campaign.name}")
    if unsampled:
        progress.update(failed=unsampled)
    submitted: list[int] = []
    interrupted = False
    try:
        if specs:
            with client_for(scheduler, workers) as client:
                _fly_all(client, campaign, specs, store, progress, submitted, on_result, keep_histories)
    except KeyboardInterrupt:
        interrupted = True
    store.flush()
    progress.close()
    written = [store.path]
    if interrupted:
        _say(f"interrupted: {len(store.done())} runs recorded in {store.path}; add --resume to fly the rest")
        return Outcome(tuple(submitted), progress.failed, True, None, tuple(written))
    result = summary.summarise(store.rows, campaign, runs)
    path = out / SUMMARY_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    tmp.replace(path)
    written.append(path)
    if plots_wanted:
        written += plots.write_all(store.rows, result, campaign, out)
    return Outcome(tuple(submitted), progress.failed, False, result, tuple(written))
