#!/usr/bin/env python3
"""Print the vehicle's telemetry once a second with MAVSDK, until Ctrl-C (or --count lines).

    python missions/telemetry.py [--connect udpin://0.0.0.0:14540] [--count N]
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from mavsdk.asyncio import System
from mavsdk.asyncio.plugins.info import InfoAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from _common import connected


async def run(url: str, count: int) -> None:
    """Print identity once, then one telemetry line per second (``count`` lines; 0 = forever)."""
    async with connected(url, "telemetry", TelemetryAsync, InfoAsync) as (system, telemetry, info):
        await _print(system, telemetry, info, count)


async def _print(system: System, telemetry: TelemetryAsync, info: InfoAsync, count: int) -> None:
    """Identity once, then the telemetry lines."""
    print(f"autopilot {(await system.autopilot_type()).name}, vehicle {(await system.vehicle_type()).name}")
    await asyncio.sleep(1.5)  # let AUTOPILOT_VERSION and the first streams arrive
    try:
        version = await info.get_version()
        print(f"flight software {version.flight_sw_major}.{version.flight_sw_minor}.{version.flight_sw_patch}")
    except Exception as exc:  # the identity is optional for the printout
        print(f"no version yet: {exc}")
    n = 0
    while count == 0 or n < count:
        pos = await telemetry.position()
        health = await telemetry.health()
        gps = await telemetry.gps_info()
        battery = await telemetry.battery()
        print(
            f"{(await telemetry.flight_mode()).name:<16} armed={await telemetry.armed()!s:<5}"
            f" {(await telemetry.landed_state()).name:<10}"
            f" lat={pos.latitude_deg:.7f} lon={pos.longitude_deg:.7f} rel_alt={pos.relative_altitude_m:6.2f} m"
            f" gps={gps.fix_type.name} sats={gps.num_satellites}"
            f" bat={battery.voltage_v:.1f} V"
            f" health(gpos={health.is_global_position_ok}, home={health.is_home_position_ok},"
            f" armable={health.is_armable})",
            flush=True,
        )
        n += 1
        await asyncio.sleep(1.0)


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", default="udpin://0.0.0.0:14540", help="MAVSDK URL (default %(default)s)")
    parser.add_argument("--count", type=int, default=0, help="lines to print, 0 = until Ctrl-C")
    args = parser.parse_args(argv)
    try:
        asyncio.run(run(args.connect, args.count))
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
