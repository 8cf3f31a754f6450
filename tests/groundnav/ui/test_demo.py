"""`groundnav demo` end to end: the real simulator in a subprocess, the TUI on loopback UDP."""

import os
import signal
import time
from pathlib import Path

import pytest

from groundnav.demo import demo_app, find_loop_mission
from groundnav.ui.screens.plan import PlanPane
from groundnav.ui.widgets.link_banner import LinkBanner

pytestmark = pytest.mark.e2e
#: Boot (kernels compile on a first run) plus the first GPS fix; 15 s was too tight on a loaded 2-core machine.
CONNECT_LIMIT_S = 40.0


def simulators_for_port(port_arg: str) -> list[int]:
    """PIDs of processes whose command line contains `port_arg`."""
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if "vehicle_sim" in cmdline and port_arg in cmdline:
                pids.append(int(proc.name))
    return pids


async def wait_until(pilot, condition, timeout_s: float) -> bool:
    """Let the app run until `condition()` holds; False on timeout."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        await pilot.pause(0.1)
    return True


async def test_demo_connects_uploads_shows_link_loss_and_stops_the_simulator_on_quit(tmp_path):
    mission = find_loop_mission()
    assert mission is not None, "missions/loop.plan is part of the repository"
    with demo_app(0, 0, 1.0, mission, [], tmp_path / "sim.log", False, tmp_path) as (app, proc):
        gcs_arg = next(a for a in proc.args if a.startswith("udpout:127.0.0.1:"))
        t0 = time.monotonic()
        async with app.run_test(size=(120, 40)) as pilot:
            plan = app.query_one(PlanPane)
            assert len(plan.editor.items) > 0
            status = app.snapshot.status
            while time.monotonic() - t0 < CONNECT_LIMIT_S and not (status.mode not in ("-", "") and status.gps_fix_type >= 3):
                await pilot.pause(0.25)
                status = app.snapshot.status
            elapsed = time.monotonic() - t0
            sim_log = (tmp_path / "sim.log").read_text()[-1500:]
            assert status.link_state == "ok", f"no link after {elapsed:.1f} s; simulator said:\n{sim_log}"
            assert status.gps_fix_type >= 3 and not status.mode.startswith(("-", "UNKNOWN")), (
                f"after {elapsed:.1f} s: mode {status.mode}, GPS fix {status.gps_fix_type}; simulator said:\n{sim_log}")
            assert "GPS 3D" in str(app.status_line.render())
            # upload the loop and watch the progress bar and the vehicle's answer
            await pilot.press("2", "ctrl+w")
            deadline = time.monotonic() + 10.0
            while plan.transfer_busy and time.monotonic() < deadline:
                await pilot.pause(0.1)
            result = str(plan.query_one("#plan-result").render())
            assert "upload: mission: accepted" in result and "fence: accepted" in result, result
            assert plan.query_one("#plan-progress").progress == 1.0
            # freeze the simulator: the banner comes up after the heartbeat timeout and goes on resume
            banner = app.query_one(LinkBanner)
            os.kill(proc.pid, signal.SIGSTOP)
            try:
                assert await wait_until(pilot, lambda: banner.display, 8.0), "no banner 8 s after the simulator froze"
            finally:
                os.kill(proc.pid, signal.SIGCONT)
            assert await wait_until(pilot, lambda: not banner.display, 8.0), "banner still up 8 s after the resume"
            await pilot.press("ctrl+q")
        assert simulators_for_port(gcs_arg)  # still running until the demo context ends
    assert proc.poll() is not None
    assert simulators_for_port(gcs_arg) == []


def test_stop_simulator_kills_a_child_that_ignores_sigterm():
    import subprocess
    import sys

    from groundnav.demo import stop_simulator

    child = subprocess.Popen([sys.executable, "-c", "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
                              "print('ready', flush=True); time.sleep(60)"], stdout=subprocess.PIPE)
    assert child.stdout.readline() == b"ready\n"
    assert stop_simulator(child, grace_s=0.5) == -signal.SIGKILL
