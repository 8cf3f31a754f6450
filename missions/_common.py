"""What the MAVSDK example scripts share: connecting to the autopilot and waiting on a stream.

The scripts import it as ``_common``: ``python missions/X.py`` puts missions/ on
``sys.path``. Failures exit with a message that starts with the script's name.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from collections.abc import AsyncIterator, Callable
from typing import Any

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.exceptions import MavsdkError

#: How long to wait for an autopilot's first heartbeat, s.
CONNECT_TIMEOUT_S = 30.0


@contextlib.asynccontextmanager
async def connected(url: str, prog: str, *plugin_types: Callable[[Any], Any]) -> AsyncIterator[tuple[Any, ...]]:
    """Connect as a ground station and yield ``(system, *plugins)`` for the first autopilot.

    Args:
        url: MAVSDK connection URL, e.g. ``udpin://0.0.0.0:14540``.
        prog: the script's name, for the exit message.
        plugin_types: plugin classes to build on the system (``TelemetryAsync``, ...).

    The plugins are destroyed, in order, before MAVSDK is: destroying Mavsdk while a
    plugin lives on can crash the native library. Exits when no autopilot answers
    within `CONNECT_TIMEOUT_S`.
    """
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        system = await mavsdk.first_autopilot(timeout_s=CONNECT_TIMEOUT_S)
        if system is None:
            sys.exit(f"{prog}: no autopilot on {url}")
        plugins = [plugin_type(system) for plugin_type in plugin_types]
        try:
            yield (system, *plugins)
        finally:
            for plugin in plugins:
                plugin.destroy()


async def wait_until(stream, predicate: Callable[[Any], bool], timeout_s: float, what: str, prog: str):
    """First value of an async stream satisfying ``predicate``; exits naming ``what`` on timeout.

    Args:
        stream: a MAVSDK ``subscribe_*`` stream; closed once a value matches.
        predicate: the condition waited for.
        timeout_s: how long to wait, s.
        what: what is waited for, for the exit message.
        prog: the script's name, for the exit message.
    """

    async def scan():
        async with contextlib.aclosing(stream) as values:
            async for value in values:
                if predicate(value):
                    return value

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    except TimeoutError:
        sys.exit(f"{prog}: timed out after {timeout_s:.0f} s waiting for {what}")


async def step(what: str, request, prog: str, hint: str = ""):
    """Await one MAVSDK request; when the vehicle refuses it, exit naming the step and the result.

    Args:
        what: the step in words ("upload of loop.plan"), for the exit message.
        request: the awaitable MAVSDK call.
        prog: the script's name, for the exit message.
        hint: what the user can do about it, appended to the message.
    """
    try:
        return await request
    except MavsdkError as exc:
        result = getattr(exc, "result", None)
        name = getattr(result, "name", None) or str(exc)
        sys.exit(f"{prog}: {what} refused ({name})" + (f"; {hint}" if hint else ""))
