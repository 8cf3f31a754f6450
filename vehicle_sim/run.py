"""`vehicle-sim run`: the closed-loop vehicle as a PX4-compatible MAVLink 2 endpoint.

Like PX4 SITL it pushes to a ground station on UDP 14550 and to an API client
(MAVSDK) on 14540 and answers whoever talks to it. It heartbeats MAV_STATE_BOOT
within 2 s of start while the flight computer is built and compiled,
prints ``vehicle-sim: ready`` once it streams and accepts commands, a status
line every 5 s, and stops cleanly on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading
from pathlib import Path

from vehicle_sim.profile_option import add_world_profile_option
from vehicle_sim.signing_options import add_signing_options


def _home(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--home {text!r}: expected LAT,LON,ALT in degrees and metres") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and -500 <= alt <= 10000):
        raise argparse.ArgumentTypeError(f"--home {text!r}: latitude, longitude or altitude out of range")
    return lat, lon, alt


def _wind(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or values[0] < 0 or values[0] > 30:
        raise argparse.ArgumentTypeError(
            f"--wind {text!r}: expected SPEED[,FROM_DEG] (m/s 0-30, degrees clockwise from north)"
        )
    return values[0], values[1] if len(values) == 2 else 45.0


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.01 <= value <= 1000:
        raise argparse.ArgumentTypeError(f"--speed {text!r}: expected a number in [0.01, 1000]")
    return value


def _sysid(text: str) -> int:
    if not text.isdigit() or not 1 <= int(text) <= 250:
        raise argparse.ArgumentTypeError(f"--sysid {text!r}: expected a MAVLink system id 1..250")
    return int(text)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``run`` subcommand."""
    p = sub.add_parser(
        "run",
        help="run the vehicle as a PX4-compatible MAVLink endpoint (MAVSDK, QGC, MAVProxy, groundnav)",
        description=__doc__.splitlines()[0],
    )
    p.add_argument("--gcs", default="udpout:127.0.0.1:14550", metavar="URL",
                   help="ground-station link, NORMAL stream rates (default %(default)s)")
    p.add_argument("--api", default="udpout:127.0.0.1:14540", metavar="URL",
                   help="API link (MAVSDK), ONBOARD stream rates (default %(default)s); "
                        "URLs: udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT, "
                        "serial:DEVICE[:BAUD] or DEVICE[,BAUD] (a telemetry radio; baud default 57600)")  # fmt: skip
    p.add_argument("--companion", default=None, metavar="URL",
                   help="a third link for a companion computer, ONBOARD stream rates, like PX4's onboard"
                        " MAVLink instance on TELEM2 (PX4 SITL: udpin:127.0.0.1:14580); default off")
    p.add_argument("--nav", choices=("internal", "external"), default="internal",
                   help="what guidance and control fly on: internal (default) the own SR-CDKF; external a"
                        " companion's ODOMETRY (PX4's EKF2_EV_CTRL idea), the own filter kept as a monitor and"
                        " flown on again when ODOMETRY stops for 0.5 s")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="X",
                   help="simulate X times faster than real time (default 1)")
    p.add_argument("--home", type=_home, default=None, metavar="LAT,LON,ALT",
                   help="launch site, degrees and m AMSL (default the paper's, 32.06,118.79,20)")
    p.add_argument("--wind", type=_wind, default=None, metavar="SPEED[,FROM_DEG]",
                   help="mean wind, m/s, blowing from FROM_DEG (default 45); overrides the scenario's")
    p.add_argument("--sysid", type=_sysid, default=None, metavar="N",
                   help="MAVLink system id 1..250, as MAV_SYS_ID (default the --params file's MAV_SYS_ID, else 1); "
                        "give each vehicle its own to fly several from one ground station")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="the world's random seed (default 0)")
    p.add_argument("--scenario", type=Path, default=None, metavar="FILE",
                   help="scenario TOML: wind and scheduled faults")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="parameter file (QGC .params or NAME VALUE lines) applied at boot")
    add_world_profile_option(p)
    add_signing_options(p)
    p.set_defaults(func=run)


def _system_id(args: argparse.Namespace) -> int:
    """``--sysid``, else the parameter file's MAV_SYS_ID, else 1 (read before boot: the boot
    heartbeat already carries it)."""
    if args.sysid is not None:
        return args.sysid
    if args.params:
        from vehicle_sim.autopilot.params import ParamStore

        params = ParamStore()
        if not params.load_file(args.params):
            return int(params["MAV_SYS_ID"])
    return 1


def _build(args: argparse.Namespace, system_id: int):
    """Construct and warm up the closed loop (runs in the boot worker thread)."""
    from vehicle_sim.autopilot.params import ParamStore
    from vehicle_sim.geodesy import Home
    from vehicle_sim.flight_vehicle import FlightVehicle
    from vehicle_sim.scenario import Scenario, load_scenario
    from vehicle_sim.simulate import Simulation

    from vehicle_sim.warmup import warm_kernel_cache

    problem = warm_kernel_cache()  # compiles outside this process, so the boot heartbeat keeps going
    if problem:
        print(f"vehicle-sim: {problem}; compiling in-process", file=sys.stderr, flush=True)
    scenario = (load_scenario(args.scenario) if args.scenario else Scenario()).with_profile(args.world_profile)
    if args.wind is not None:
        speed, from_deg = args.wind
        wind = dataclasses.replace(scenario.wind, mean_speed_mps=speed, mean_from_deg=from_deg)
        scenario = dataclasses.replace(scenario, wind=wind)
    params = ParamStore()
    if args.params:
        problems = params.load_file(args.params)
        if problems:
            raise ValueError(f"{args.params}: " + "; ".join(problems))
    params.set("MAV_SYS_ID", system_id)  # the parameter says what the link speaks as
    home = Home(*args.home) if args.home else Home()
    vehicle = FlightVehicle(Simulation(scenario=scenario, params=params, seed=args.seed, home=home), nav=args.nav)
    vehicle.step()  # the first step compiles the numerical kernels
    vehicle.snapshot()
    return vehicle


def run(args: argparse.Namespace) -> int:
    """Handler of ``vehicle-sim run``; returns the exit code."""
    from vehicle_sim.mavlink.boot import BootFailed, boot
    from vehicle_sim.mavlink.transport import Link, parse_url

    for path, what in ((args.scenario, "scenario"), (args.params, "params")):
        if path is not None and not path.is_file():
            why = "is not a regular file" if path.exists() else "not found"
            print(f"vehicle-sim run: {what} file {path} {why}", file=sys.stderr)
            return 2
    from vehicle_sim.scenario import WORLD_PROFILES
    from vehicle_sim.signing_options import policy_from_args

    if args.world_profile is not None and args.world_profile not in WORLD_PROFILES:
        print(f"vehicle-sim run: unknown --world-profile {args.world_profile!r} (known: {', '.join(WORLD_PROFILES)})",
              file=sys.stderr)  # fmt: skip
        return 2

    try:
        signing = policy_from_args(args)
    except ValueError as exc:
        print(f"vehicle-sim run: {exc}", file=sys.stderr)
        return 2
    links: list[Link] = []
    try:
        urls = [parse_url(args.api), parse_url(args.gcs)]
        if args.companion is not None:
            urls.append(parse_url(args.companion))
        for url in urls:
            links.append(Link(url))
    except (ValueError, OSError) as exc:
        for link in links:
            link.close()
        print(f"vehicle-sim run: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    try:
        api, gcs, *companion = (link.describe() for link in links)
        signed = "signed" if signing.key is not None else "unsigned"
        system_id = _system_id(args)
        third = f", companion link {companion[0]}" if companion else ""
        third += "; flying on the companion's ODOMETRY (--nav external)" if args.nav == "external" else ""
        print(f"vehicle-sim: booting system {system_id}; api link {api}, gcs link {gcs}{third}; {signed}", flush=True)
        try:
            vehicle = boot(links, lambda: _build(args, system_id), stop, signing=signing, system_id=system_id)
        except BootFailed as exc:
            print(f"vehicle-sim run: cannot build the vehicle: {exc}", file=sys.stderr)
            return 1
        if vehicle is None:
            return 0
        from vehicle_sim.mavlink.runner import Runner, SimulationFailed
        from vehicle_sim.mavlink.streams import LinkKind

        kinds = [LinkKind.API, LinkKind.GCS] + [LinkKind.API] * (len(links) - 2)  # the companion's: onboard
        runner = Runner(vehicle, links, kinds, args.speed, sys.stdout, signing, system_id)
        try:
            runner.run(stop)
        except SimulationFailed as exc:
            print(f"vehicle-sim run: the simulation failed {exc}", file=sys.stderr)
            return 1
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        for link in links:
            link.close()
    print("vehicle-sim: stopped", flush=True)
    return 0
