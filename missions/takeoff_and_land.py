#!/usr/bin/env python3
"""Take off, hover, and land with MAVSDK (Action plugin), against ``vehicle-sim run`` or PX4.

    python missions/takeoff_and_land.py [--altitude 5] [--hover 10] [--connect udpin://0.0.0.0:14540]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def first(stream, predicate, timeout_s: float, what: str):
    """First value of an async stream satisfying ``predicate``; exits naming ``what`` on timeout."""

    async def scan():
        async with contextlib.aclosing(stream) as values:
            async for value in values:
                if predicate(value):
                    return value

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    except TimeoutError:
        sys.exit(f"takeoff_and_land: timed out after {timeout_s:.0f} s waiting for {what}")


async def run(url: str, altitude_m: float, hover_s: float) -> None:
    """Arm, climb to ``altitude_m`` above home, hover ``hover_s`` seconds, land, wait for disarm."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        system = await mavsdk.first_autopilot(timeout_s=30.0)
        if system is None:
            sys.exit(f"takeoff_and_land: no autopilot on {url}")
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        try:
            await _fly(telemetry, action, altitude_m, hover_s)
        finally:
            # Plugins first: destroying Mavsdk while a plugin lives on can crash the native library.
            telemetry.destroy()
            action.destroy()


async def _fly(telemetry: TelemetryAsync, action: ActionAsync, altitude_m: float, hover_s: float) -> None:
    """The flight itself, once connected."""
    await first(telemetry.subscribe_health(),
                lambda h: h.is_global_position_ok and h.is_home_position_ok, 60.0, "health")  # fmt: skip
    await action.set_takeoff_altitude(altitude_m)
    await action.arm()
    await action.takeoff()
    print(f"taking off to {altitude_m:.1f} m")
    await first(telemetry.subscribe_position(),
                lambda p: p.relative_altitude_m > altitude_m - 0.5, 120.0, "takeoff altitude")  # fmt: skip
    print(f"hovering {hover_s:.0f} s")
    await asyncio.sleep(hover_s)
    await action.land()
    print("landing")
    await first(telemetry.subscribe_in_air(), lambda air: not air, 120.0, "touchdown")
    await first(telemetry.subscribe_armed(), lambda armed: not armed, 60.0, "disarm")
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
