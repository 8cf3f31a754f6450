#!/usr/bin/env python3
"""Fly a mission file with MAVSDK: connect, wait for health, upload, arm, start, return, land.

Works against ``vehicle-sim run`` and PX4 SITL alike::

    vehicle-sim run &                          # pushes MAVLink to 127.0.0.1:14540
    python missions/fly_mission.py missions/loop.plan
    python missions/fly_mission.py missions/hover.waypoints --connect udpin://0.0.0.0:14541

A ``QGC WPL 110`` file's row 0 is the planned home (as QGroundControl reads
it), so it is not uploaded. When the mission is finished the script commands
RTL unless the last item lands (NAV_LAND) or returns (NAV_RETURN_TO_LAUNCH)
by itself, then waits until the vehicle has landed and disarmed (exit status
0); any failure (a refused upload, arming or start included) exits non-zero
with a message naming what did not happen, never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from _common import connected, step, wait_until

PROG = "fly_mission"
NAV_RETURN_TO_LAUNCH, NAV_LAND = 20, 21


async def load_items(mission_raw: MissionRawAsync, path: Path) -> list[MissionItem]:
    """The MISSION_ITEM_INTs to upload from a .plan or .waypoints file."""
    if path.suffix == ".plan":
        return list((await mission_raw.import_qgroundcontrol_mission(str(path))).mission_items)
    items = list((await mission_raw.import_mission_planner_mission(str(path))).mission_items)
    if path.read_text().startswith("QGC WPL 110") and items:
        items = items[1:]  # row 0 is the planned home, not a mission item
    for seq, item in enumerate(items):
        item.seq, item.current = seq, int(seq == 0)
    return items


async def fly(path: Path, url: str, timeout_s: float) -> bool:
    """Fly ``path`` on the autopilot at ``url``; True when it ended landed and disarmed."""
    plugins = (TelemetryAsync, ActionAsync, MissionRawAsync)
    async with connected(url, PROG, *plugins) as (_, telemetry, action, mission_raw):
        return await _fly(path, timeout_s, telemetry, action, mission_raw)


async def _fly(
    path: Path, timeout_s: float, telemetry: TelemetryAsync, action: ActionAsync, mission_raw: MissionRawAsync
) -> bool:
    """The flight itself, once connected."""
    print("connected; waiting for global position and home")
    await wait_until(
        telemetry.subscribe_health(),
        lambda h: h.is_global_position_ok and h.is_home_position_ok,
        60.0,
        "global position and home",
        PROG,
    )
    items = await step(f"reading {path}", load_items(mission_raw, path), PROG, "is it a QGC .plan or .waypoints file?")
    print(f"uploading {len(items)} items from {path.name}")
    await step(
        f"upload of {path.name}",
        mission_raw.upload_mission(items),
        PROG,
        f"the vehicle kept its old mission; `groundnav mission upload {path}` names the bad item",
    )
    await step("arming", action.arm(), PROG, "the vehicle's reason is in its STATUSTEXT (`groundnav status`)")
    await step("mission start", mission_raw.start_mission(), PROG)
    print("mission started")

    async def progress() -> None:
        # Poll: MAVSDK may emit the last progress update just before it
        # counts the mission as finished.
        last = None
        while not await mission_raw.is_mission_finished():
            p = await mission_raw.mission_progress()
            if (p.current, p.total) != last:
                last = (p.current, p.total)
                print(f"mission progress {p.current}/{p.total}", flush=True)
            await asyncio.sleep(0.2)

    try:
        await asyncio.wait_for(progress(), timeout_s)
    except TimeoutError:
        sys.exit(f"{PROG}: mission not finished after {timeout_s:.0f} s")
    print("mission finished")
    lands_itself = items[-1].command in (NAV_LAND, NAV_RETURN_TO_LAUNCH)
    if not lands_itself and await telemetry.in_air():
        print("returning to launch")
        await action.return_to_launch()
    await wait_until(telemetry.subscribe_in_air(), lambda air: not air, 300.0, "landing", PROG)
    await wait_until(telemetry.subscribe_armed(), lambda armed: not armed, 60.0, "disarm", PROG)
    print("landed and disarmed")
    return True


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission", type=Path, help="a QGC .plan or QGC WPL 110 .waypoints file")
    parser.add_argument(
        "--connect", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL (default %(default)s)"
    )
    parser.add_argument(
        "--timeout", type=float, default=1200.0, help="longest the mission may take, s (default %(default)s)"
    )
    args = parser.parse_args(argv)
    if not args.mission.is_file():
        parser.error(f"mission file {args.mission} not found")
    return 0 if asyncio.run(fly(args.mission, args.connect, args.timeout)) else 1


if __name__ == "__main__":
    sys.exit(main())
