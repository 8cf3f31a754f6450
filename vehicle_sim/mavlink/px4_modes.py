"""PX4 flight modes as MAVLink carries them: packed ``custom_mode`` and ``base_mode``.

``custom_mode = main << 16 | sub << 24`` (PX4 ``px4_custom_mode.h``); MAVSDK,
QGC and MAVProxy decode the mode from it. ``base_mode`` is rebuilt from the
mode's control flags as PX4's HEARTBEAT stream does.
"""

from __future__ import annotations

import enum
import math

from vehicle_sim.mavlink.wire import mav


class Px4Mode(enum.Enum):
    """A PX4 mode as (main mode, sub mode)."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)

    @property
    def main(self) -> int:
        """PX4 main mode number."""
        return self.value[0]

    @property
    def sub(self) -> int:
        """PX4 auto sub-mode number (0 outside AUTO)."""
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT ``custom_mode``: main in byte 2, sub in byte 3."""
        return (self.main << 16) | (self.sub << 24)

    def base_mode(self, armed: bool) -> int:
        """HEARTBEAT ``base_mode`` flags for this mode (PX4's rules)."""
        flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if armed:
            flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        if self.main == 4:
            flags |= (
                mav.MAV_MODE_FLAG_AUTO_ENABLED
                | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
                | mav.MAV_MODE_FLAG_GUIDED_ENABLED
            )
        elif self is Px4Mode.OFFBOARD:
            flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        elif self is Px4Mode.ACRO:
            flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        else:
            flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
        return flags


_BY_MAIN_SUB = {mode.value: mode for mode in Px4Mode}


def mode_from_custom(main: int, sub: int) -> Px4Mode | None:
    """The mode for PX4 main/sub numbers; AUTO sub 0 means MISSION as in PX4.

    Returns:
        The mode, or None for numbers this vehicle does not fly.
    """
    if main == 4 and sub == 0:
        return Px4Mode.AUTO_MISSION
    if main == 3 and sub == 2:  # POSCTL.SLOW flies as POSCTL here
        return Px4Mode.POSCTL
    return _BY_MAIN_SUB.get((main, sub))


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
        return None if main_i is None else mode_from_custom(main_i, sub_i)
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
