#!/usr/bin/env python3
"""Take off, hover, and land with MAVSDK (Action plugin), against ``vehicle-sim run`` or PX4.

    python missions/takeoff_and_land.py [--altitude 5] [--hover 10] [--connect udpin://0.0.0.0:14540]
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from _common import connected, step, wait_until

PROG = "takeoff_and_land"


async def run(url: str, altitude_m: float, hover_s: float) -> None:
    """Arm, climb to ``altitude_m`` above home, hover ``hover_s`` seconds, land, wait for disarm."""
    async with connected(url, PROG, TelemetryAsync, ActionAsync) as (_, telemetry, action):
        await _fly(telemetry, action, altitude_m, hover_s)


async def _fly(telemetry: TelemetryAsync, action: ActionAsync, altitude_m: float, hover_s: float) -> None:
    """The flight itself, once connected."""
    await wait_until(telemetry.subscribe_health(),
                     lambda h: h.is_global_position_ok and h.is_home_position_ok, 60.0, "health", PROG)  # fmt: skip
    await step(f"takeoff altitude {altitude_m:g} m", action.set_takeoff_altitude(altitude_m), PROG)
    await step("arming", action.arm(), PROG, "the vehicle's reason is in its STATUSTEXT (`groundnav status`)")
    await step("takeoff", action.takeoff(), PROG)
    print(f"taking off to {altitude_m:.1f} m")
    await wait_until(telemetry.subscribe_position(),
                     lambda p: p.relative_altitude_m > altitude_m - 0.5, 120.0, "takeoff altitude", PROG)  # fmt: skip
    print(f"hovering {hover_s:.0f} s")
    await asyncio.sleep(hover_s)
    await step("land", action.land(), PROG)
    print("landing")
    await wait_until(telemetry.subscribe_in_air(), lambda air: not air, 120.0, "touchdown", PROG)
    await wait_until(telemetry.subscribe_armed(), lambda armed: not armed, 60.0, "disarm", PROG)
    print("landed and disarmed")


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connect", default="udpin://0.0.0.0:14540", help="MAVSDK URL (default %(default)s)")
    parser.add_argument("--altitude", type=float, default=5.0, help="m above home (default %(default)s)")
    parser.add_argument("--hover", type=float, default=10.0, help="hover time, s (default %(default)s)")
    args = parser.parse_args(argv)
    asyncio.run(run(args.connect, args.altitude, args.hover))
    return 0


if __name__ == "__main__":
    sys.exit(main())
