"""PX4 flight modes: HEARTBEAT ``custom_mode`` <-> names, and DO_SET_MODE parameters.

PX4 packs ``custom_mode = main << 16 | sub << 24``. Names follow MAVSDK's
``Telemetry.FlightMode`` (HOLD, MISSION, ...) except ``RTL``; `mode_from_name`
also accepts PX4's ``AUTO.LOITER`` style and the common aliases, pymavlink's and
MAVProxy's (LOITER, FOLLOWME) among them.

Why not pymavlink's ``mavutil.px4_map`` / ``interpret_px4_mode``: they know 13 of
the 20 modes here (no READY, ORBIT, POSCTL.SLOW, PRECLAND, VTOL_TAKEOFF, SIMPLE,
TERMINATION), call HOLD "LOITER", answer "UNKNOWN" without the numbers, and
importing ``mavutil`` outside `groundnav.link` would give the model its import-time
side effects. A test checks this table against theirs instead.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Px4Mode:
    """One PX4 mode.

    Attributes:
        name: display name (``HOLD``).
        main: PX4 main mode number.
        sub: PX4 sub mode number (0 if none).
        px4_name: PX4's own dotted name (``AUTO.LOITER``).
    """

    name: str
    main: int
    sub: int
    px4_name: str

    @property
    def custom_mode(self) -> int:
        """The HEARTBEAT ``custom_mode`` value."""
        return self.main << 16 | self.sub << 24


_AUTO = 4
PX4_MODES: tuple[Px4Mode, ...] = (
    Px4Mode("MANUAL", 1, 0, "MANUAL"),
    Px4Mode("ALTCTL", 2, 0, "ALTCTL"),
    Px4Mode("POSCTL", 3, 0, "POSCTL"),
    Px4Mode("ORBIT", 3, 1, "POSCTL.ORBIT"),
    Px4Mode("POSCTL_SLOW", 3, 2, "POSCTL.SLOW"),
    Px4Mode("READY", _AUTO, 1, "AUTO.READY"),
    Px4Mode("TAKEOFF", _AUTO, 2, "AUTO.TAKEOFF"),
    Px4Mode("HOLD", _AUTO, 3, "AUTO.LOITER"),
    Px4Mode("MISSION", _AUTO, 4, "AUTO.MISSION"),
    Px4Mode("RTL", _AUTO, 5, "AUTO.RTL"),
    Px4Mode("LAND", _AUTO, 6, "AUTO.LAND"),
    Px4Mode("FOLLOW_ME", _AUTO, 8, "AUTO.FOLLOW_TARGET"),
    Px4Mode("PRECLAND", _AUTO, 9, "AUTO.PRECLAND"),
    Px4Mode("VTOL_TAKEOFF", _AUTO, 10, "AUTO.VTOL_TAKEOFF"),
    Px4Mode("ACRO", 5, 0, "ACRO"),
    Px4Mode("OFFBOARD", 6, 0, "OFFBOARD"),
    Px4Mode("STABILIZED", 7, 0, "STABILIZED"),
    Px4Mode("RATTITUDE", 8, 0, "RATTITUDE"),
    Px4Mode("SIMPLE", 9, 0, "SIMPLE"),
    Px4Mode("TERMINATION", 10, 0, "TERMINATION"),
)

_BY_NUMBERS = {(m.main, m.sub): m for m in PX4_MODES}
_ALIASES = {
    "LOITER": "HOLD",
    "POSITION": "POSCTL",
    "ALTITUDE": "ALTCTL",
    "AUTO": "MISSION",
    "RETURN": "RTL",
    "RETURN_TO_LAUNCH": "RTL",
    "STABILIZE": "STABILIZED",
    "FOLLOWME": "FOLLOW_ME",  # pymavlink's px4_map / MAVProxy name
}
_BY_NAME = {m.name: m for m in PX4_MODES} | {m.px4_name: m for m in PX4_MODES}
_BY_NAME |= {alias: _BY_NAME[target] for alias, target in _ALIASES.items()}

MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1


def px4_mode(custom_mode: int) -> Px4Mode | None:
    """The PX4 mode packed in a HEARTBEAT ``custom_mode``, or None if unknown."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    mode = _BY_NUMBERS.get((main, sub))
    if mode is None and main != _AUTO:
        mode = _BY_NUMBERS.get((main, 0))  # e.g. an unknown POSCTL sub mode
    return mode


def mode_name(autopilot: int, base_mode: int, custom_mode: int) -> str:
    """A display name for a HEARTBEAT's mode.

    Args:
        autopilot: HEARTBEAT ``autopilot`` (MAV_AUTOPILOT).
        base_mode: HEARTBEAT ``base_mode`` bits.
        custom_mode: HEARTBEAT ``custom_mode``.

    Returns:
        ``"HOLD"`` etc. for PX4; ``"UNKNOWN(<main>.<sub>)"`` for PX4 numbers we do not
        know; ``"CUSTOM(<n>)"`` for other autopilots.
    """
    if autopilot == MAV_AUTOPILOT_PX4 and base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        mode = px4_mode(custom_mode)
        if mode is not None:
            return mode.name
        return f"UNKNOWN({(custom_mode >> 16) & 0xFF}.{(custom_mode >> 24) & 0xFF})"
    return f"CUSTOM({custom_mode})"


def mode_from_name(name: str) -> Px4Mode:
    """Look a mode up by display name, PX4 name or alias (case-insensitive).

    Raises:
        ValueError: unknown name (the message lists the valid ones).
    """
    mode = _BY_NAME.get(name.strip().upper())
    if mode is None:
        valid = ", ".join(m.name for m in PX4_MODES)
        raise ValueError(f"unknown flight mode {name!r}; PX4 modes: {valid}")
    return mode
