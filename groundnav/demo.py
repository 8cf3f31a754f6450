"""`groundnav demo`: the simulator and the TUI together, the paper's waypoint loop in the planner.

Starts `vehicle-sim run` in a subprocess at real time, sending to the TUI's UDP port,
opens the TUI on that port with `missions/loop.plan` loaded, and stops the simulator
when the TUI quits (SIGTERM, then SIGKILL after a grace period). On Linux the child
also gets the parent-death signal, so no simulator outlives a killed demo.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from groundnav.ui.app import GroundnavApp

#: The paper's waypoint loop, looked for beside the package and in the working directory.
LOOP_MISSION = Path("missions") / "loop.plan"
DEFAULT_PORT = 14550
STOP_GRACE_S = 5.0
_PR_SET_PDEATHSIG = 1
#: Shown in the messages log when the demo opens.
DEMO_NOTES = (
    "demo: the simulator is starting; wait for GPS 3D and EST green in the status line",
    "demo: 2 = plan (the loop is loaded), ctrl+w = upload, 1 = fly, a = arm, m = start mission (each confirmed with y)",
    "demo: r = RTL, l = land, ? = every key, : = command line (e.g. mode hold), ctrl+q = quit (stops the simulator)",
)


def find_loop_mission() -> Path | None:
    """The loop mission file of the repository (or the working directory), if present."""
    for base in (Path(__file__).resolve().parents[1], Path.cwd()):
        path = base / LOOP_MISSION
        if path.is_file():
            return path
    return None


def free_udp_port() -> int:
    """An unused loopback UDP port."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> None:
    """In the child: receive SIGTERM when the demo process dies (Linux; harmless elsewhere)."""
    try:
        ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def simulator_command(gcs_port: int, api_port: int, speed: float, extra: list[str]) -> list[str]:
    """The `vehicle-sim run` command line for the demo."""
    return [
        sys.executable, "-m", "vehicle_sim", "run",
        "--gcs", f"udpout:127.0.0.1:{gcs_port}",
        "--api", f"udpout:127.0.0.1:{api_port}",
        "--speed", f"{speed:g}",
        *extra,
    ]


def start_simulator(command: list[str], log_path: Path | None) -> subprocess.Popen:
    """Start the simulator; its output goes to `log_path` (or is discarded) so it never draws on the TUI."""
    out = open(log_path, "ab") if log_path is not None else subprocess.DEVNULL  # noqa: SIM115 - closed by the child's exit
    try:
        return subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent)
    finally:
        if log_path is not None:
            out.close()


def stop_simulator(proc: subprocess.Popen, grace_s: float = STOP_GRACE_S) -> int:
    """SIGTERM the simulator, SIGKILL it if it is still there after `grace_s`; its exit code."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register `groundnav demo`."""
    p = sub.add_parser("demo", help="fly the paper's waypoint loop: simulator + TUI in one command")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"UDP port between them (default {DEFAULT_PORT}; 0 = any free)")
    p.add_argument("--api-port", type=int, default=0, help="simulator's API (MAVSDK) port (default: any free)")
    p.add_argument("--speed", type=float, default=1.0, help="simulation speed (default 1 = real time)")
    p.add_argument("--mission", type=Path, default=None, help="mission to open in the planner (default missions/loop.plan)")
    p.add_argument("--sim-log", type=Path, default=Path("logs") / "demo-vehicle-sim.log", help="where the simulator's output goes")
    p.add_argument("--log-dir", type=Path, default=Path("logs"), help="tlog directory")
    p.add_argument("--no-log", action="store_true", help="record no tlog")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="sign the link on both sides with this key file (see groundnav status --help)")
    p.add_argument("sim_args", nargs=argparse.REMAINDER, help="after --: more `vehicle-sim run` options (--wind, --seed ...)")
    p.set_defaults(func=run_demo)


@contextmanager
def demo_app(
    port: int,
    api_port: int,
    speed: float,
    mission_path: Path | None,
    sim_args: list[str],
    sim_log: Path | None,
    log_enabled: bool,
    log_dir: Path,
    signing_key: Path | None = None,
) -> Iterator[tuple[GroundnavApp, subprocess.Popen]]:
    """The simulator subprocess and a TUI connected to it; leaving stops both.

    Args:
        port: UDP port the TUI listens on and the simulator sends to (0 = any free).
        api_port: The simulator's API port (0 = any free).
        speed: Simulation speed (1 = real time).
        mission_path: Mission opened in the planner (None: none).
        sim_args: More `vehicle-sim run` options.
        sim_log: File for the simulator's output (None: discarded).
        log_enabled: Record a tlog.
        log_dir: Where the tlog goes.
        signing_key: Key file both sides sign with (None: no signing).

    Yields:
        (the app, not yet running; the simulator process).

    Raises:
        CommandFailed: The mission cannot be read or the port cannot be opened.
    """
    from groundnav.commands.common import CommandFailed
    from groundnav.config import load_config, with_overrides
    from groundnav.station import Station
    from groundnav.ui.app import GroundnavApp
    from groundnav.ui.cli import load_initial_mission
    from groundnav.ui.live import LiveSession

    port = port or free_udp_port()
    api_port = api_port or free_udp_port()
    mission = load_initial_mission(mission_path)
    config = with_overrides(
        load_config(None),
        link={"url": f"udpin:127.0.0.1:{port}", "signing_key": "" if signing_key is None else str(signing_key)},
        log={"enabled": log_enabled, "log_dir": str(log_dir)},
    )
    if signing_key is not None:
        from groundnav.link.signing import SigningKeyError, load_key

        try:
            load_key(signing_key)  # before the simulator starts, so the error is the key's
        except SigningKeyError as exc:
            raise CommandFailed(str(exc)) from None
        sim_args = [*sim_args, "--signing-key", str(signing_key)]
    if sim_log is not None:
        sim_log.parent.mkdir(parents=True, exist_ok=True)
    # The simulator starts before any thread of ours exists (preexec_fn is only safe then).
    proc = start_simulator(simulator_command(port, api_port, speed, sim_args), sim_log)
    try:
        try:
            station = Station.open(config, log_name="demo")
        except OSError as exc:
            raise CommandFailed(f"cannot listen on UDP {port}: {exc} (try --port 0)") from None
        app = GroundnavApp(session=LiveSession(station), mission=mission, mission_path=mission_path,
                           start_screen="fly", notes=DEMO_NOTES, quit_stops_vehicle=True)
        try:
            yield app, proc
        finally:
            app.session.close()
    finally:
        stop_simulator(proc)


def run_demo(args: argparse.Namespace) -> int:
    """Entry point of `groundnav demo`."""
    extra = [a for a in args.sim_args if a != "--"]
    mission_path = args.mission or find_loop_mission()
    with demo_app(args.port, args.api_port, args.speed, mission_path, extra, args.sim_log, not args.no_log, args.log_dir,
                  args.signing_key) as (app, proc):
        def on_signal(*_: object) -> None:
            # SIGTERM, or SIGHUP when the terminal closes: the simulator goes first, whatever
            # state the screen is in; a TUI that lost its terminal may never finish exiting.
            proc.terminate()
            app.exit()
            last_resort = threading.Timer(3.0, os._exit, (1,))
            last_resort.daemon = True  # a clean exit before then ends the process as usual
            last_resort.start()

        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGHUP)}
        try:
            app.run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    print(f"groundnav demo: simulator stopped (exit code {proc.returncode})", file=sys.stderr)
    return 0
