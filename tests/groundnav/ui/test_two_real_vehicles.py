"""The TUI against two real `vehicle-sim run --sysid 1|2` processes pushing to its one port (issue 17).

Keys only: the planner uploads a mission to the vehicle followed, F5 switches, and each
vehicle then shows its own mission (status line WP total, the planner's sync), its own
parameters (vehicle 2 boots with MIS_TAKEOFF_ALT 7.5 from a `--params` file) and its own
system id on the status line.
"""

from __future__ import annotations

import subprocess
import sys
import time
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest

from groundnav.config import load_config, with_overrides
from groundnav.model.mission import Mission, waypoint
from groundnav.station import Station
from groundnav.ui.app import GroundnavApp
from groundnav.ui.live import LiveSession
from tests.groundnav.test_cli_vehicle_sim import stop

REPO = Path(__file__).resolve().parents[3]
HOME_LAT_DEG, HOME_LON_DEG = 32.06, 118.79  # vehicle-sim run's default home
pytestmark = pytest.mark.e2e


@contextmanager
def vehicle(sysid: int, gcs_port: int, *extra: str):
    """A `vehicle-sim run --sysid N` sending its GCS link to ``gcs_port``; stopped on exit."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vehicle_sim", "run", "--sysid", str(sysid), "--gcs", f"udpout:127.0.0.1:{gcs_port}",
         "--api", "udpin:127.0.0.1:0", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
    )  # fmt: skip
    try:
        yield proc
    finally:
        stop(proc)


def _ready(proc: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    for line in proc.stdout:
        if "vehicle-sim: ready" in line:
            return
        assert time.monotonic() < deadline, "vehicle-sim did not get ready"
    raise AssertionError(f"vehicle-sim exited with {proc.wait()}")


def _mission(n: int, north_deg: float, east_deg: float) -> Mission:
    return Mission(items=tuple(
        waypoint(HOME_LAT_DEG + (i + 1) * north_deg, HOME_LON_DEG + (i + 1) * east_deg, 10.0) for i in range(n)
    ))  # fmt: skip


async def _until(pilot, predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        await pilot.pause(0.1)


async def test_the_tui_follows_two_real_vehicles_each_with_its_own_mission_and_parameters(tmp_path):
    params = tmp_path / "v2.params"
    params.write_text("MIS_TAKEOFF_ALT 7.5\n")
    config = with_overrides(load_config(None), link={"url": "udpin:127.0.0.1:0"}, log={"enabled": False})
    session = LiveSession(Station.open(config, log_name="two-real"))
    port = session.station.link.local_address[1]
    with ExitStack() as stack:
        procs = [stack.enter_context(vehicle(1, port)), stack.enter_context(vehicle(2, port, "--params", str(params)))]
        for proc in procs:
            _ready(proc, 120.0)
        app = GroundnavApp(session=session, start_screen="plan", refresh_period_s=0.2,
                           mission=Mission())  # fmt: skip
        async with app.run_test(size=(140, 40)) as pilot:
            await _until(pilot, lambda: session.vehicles() == [1, 2], 20.0, "both vehicles heard")
            missions = {}
            for _ in range(2):
                sysid = app.snapshot.status.sysid
                missions[sysid] = _mission(3, 1.5e-4, 0.0) if sysid == 1 else _mission(5, 0.0, 1.5e-4)
                app.plan.set_mission(missions[sysid], None, dirty=True)
                await pilot.press("ctrl+w")
                await _until(pilot, lambda: not app.plan.transfer_busy, 20.0, f"upload to vehicle {sysid}")
                assert app.plan.vehicle_items == missions[sysid].items
                await _until(pilot, lambda s=sysid: app.snapshot.status.wp_total == len(missions[s].items), 10.0,
                             f"vehicle {sysid}'s MISSION_CURRENT total")  # fmt: skip
                await pilot.press("f5")
                await _until(pilot, lambda s=sysid: app.snapshot.status.sysid not in (0, s), 5.0, "the switch")
            assert set(missions) == {1, 2}
            for _ in range(2):  # each shows its own mission and parameters, switching back and forth
                sysid = app.snapshot.status.sysid
                await _until(pilot, lambda s=sysid: app.snapshot.status.wp_total == len(missions[s].items), 10.0,
                             f"vehicle {sysid}'s mission on the status line")  # fmt: skip
                assert f"SYS {sysid}" in str(app.status_line.render())
                want = 7.5 if sysid == 2 else 5.0  # the table default

                def takeoff_alt():
                    row = next((p for p in app.snapshot.params if p.name == "MIS_TAKEOFF_ALT"), None)
                    return row is not None and abs(row.value - want) < 1e-6

                await _until(pilot, takeoff_alt, 20.0, f"vehicle {sysid}'s MIS_TAKEOFF_ALT {want}")
                await pilot.press("f5")
                await _until(pilot, lambda s=sysid: app.snapshot.status.sysid not in (0, s), 5.0, "the switch")
    session.close()
