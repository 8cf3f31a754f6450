"""A real multi-process cluster: `dask scheduler` and two `dask worker` processes, `vehicle-sim campaign --scheduler`."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from vehicle_sim.campaign import spec
from vehicle_sim.campaign.results import RUNS_FILE

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("campaign")]


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout_s: float = 120.0) -> None:
    from distributed import Client

    with Client(address, timeout=timeout_s) as client:
        client.wait_for_workers(n, timeout=timeout_s)


def test_campaign_on_a_scheduler_and_two_worker_processes(tmp_path):
    text = (spec.CAMPAIGN_DIR / "smoke.toml").read_text()
    campaign = tmp_path / "tiny.toml"
    campaign.write_text(text.replace("duration_s = 20.0", "duration_s = 6.0").replace("runs = 4", "runs = 2"))
    address = f"tcp://127.0.0.1:{_free_tcp_port()}"
    port = address.rsplit(":", 1)[1]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", port, "--no-dashboard"], **quiet)]
    try:
        time.sleep(1.0)
        procs += [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                    "--host", "127.0.0.1", "--no-dashboard", "--no-nanny"], **quiet) for _ in range(2)]
        _wait_for_workers(address, 2)
        out = tmp_path / "out"
        done = subprocess.run([sys.executable, "-m", "vehicle_sim", "campaign", str(campaign), "--scheduler", address,
                               "--out", str(out), "--no-plots"], capture_output=True, text=True, timeout=240)
        assert done.returncode == 0, done.stderr[-2000:]
        assert "2 workers" in done.stderr and "2 runs recorded" in done.stdout
        rows = pq.read_table(out / RUNS_FILE).to_pylist()
        assert sorted((r["run"], r["estimator"]) for r in rows) == [(0, "ekf"), (0, "srcdkf"), (1, "ekf"), (1, "srcdkf")]
        assert all(r["error"] is None for r in rows)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
