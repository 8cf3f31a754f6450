"""PX4 flight modes as MAVLink carries them: packed ``custom_mode`` and ``base_mode``.

The mode table and ``custom_mode = main << 16 | sub << 24`` live in
`vehicle_sim.autopilot.status.Px4Mode` (re-exported here); MAVSDK, QGC and
MAVProxy decode the mode from it. ``base_mode`` is rebuilt from the mode's
control flags as PX4's HEARTBEAT stream does.
"""

from __future__ import annotations

import math

from vehicle_sim.autopilot.status import Px4Mode
from vehicle_sim.mavlink.wire import mav

__all__ = ["Px4Mode", "base_mode", "mode_from_set_mode"]


def base_mode(mode: Px4Mode, armed: bool) -> int:
    """HEARTBEAT ``base_mode`` flags for ``mode`` (PX4's rules)."""
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    if mode.main == 4:
        flags |= (
            mav.MAV_MODE_FLAG_AUTO_ENABLED
            | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
            | mav.MAV_MODE_FLAG_GUIDED_ENABLED
        )
    elif mode is Px4Mode.OFFBOARD:
        flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
    elif mode is Px4Mode.ACRO:
        flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    else:
        flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    return flags


def mode_from_set_mode(base_mode: float, main: float, sub: float) -> Px4Mode | None:
    """Decode DO_SET_MODE params (or SET_MODE fields) the way PX4's commander does.

    Args:
        base_mode: param 1, MAV_MODE_FLAG bits (NaN = none).
        main: param 2, PX4 main mode when the custom bit is set.
        sub: param 3, PX4 sub mode.

    Returns:
        The requested mode, or None when it names no mode this vehicle has.
    """
    base = _as_int(base_mode)
    if base is None:
        return None
    if base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        main_i = _as_int(main)
        sub_i = _as_int(sub) or 0
        return None if main_i is None else Px4Mode.from_numbers(main_i, sub_i)
    if base & mav.MAV_MODE_FLAG_AUTO_ENABLED:
        return Px4Mode.AUTO_MISSION
    if base & mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED and base & mav.MAV_MODE_FLAG_GUIDED_ENABLED:
        return Px4Mode.POSCTL
    if base & mav.MAV_MODE_FLAG_STABILIZE_ENABLED:
        return Px4Mode.STABILIZED
    return Px4Mode.MANUAL


def _as_int(value: float) -> int | None:
    """``int(value)`` for a finite non-negative param, else None (NaN means unset)."""
    if not math.isfinite(value) or value < 0 or value > 2**31:
        return None
    return int(value)
