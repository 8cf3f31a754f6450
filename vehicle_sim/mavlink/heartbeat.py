"""HEARTBEAT: ours at 1 Hz (and promptly after an arm or mode change), theirs watched.

MAVSDK updates ``armed`` and ``flight_mode`` only from HEARTBEAT, so one goes out
as soon as either changes — rate-limited, never one per state update. Ground
station heartbeats (MAV_TYPE_GCS, on any link) feed the link-loss failsafe.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vehicle_sim.mavlink.px4_modes import base_mode
from vehicle_sim.mavlink.routing import Sender
from vehicle_sim.mavlink.wire import Message, mav

if TYPE_CHECKING:  # the boot path imports this module before anything heavy
    from vehicle_sim.mavlink.vehicle import VehicleSnapshot

HEARTBEAT_PERIOD_S = 1.0
#: Shortest gap between an extra on-change heartbeat and the previous one.
MIN_GAP_S = 0.1


def system_status(snap: VehicleSnapshot) -> int:
    """MAV_STATE as PX4 reports it."""
    if snap.booting:
        return mav.MAV_STATE_BOOT
    if not snap.armed:
        return mav.MAV_STATE_STANDBY
    return mav.MAV_STATE_CRITICAL if snap.failsafe else mav.MAV_STATE_ACTIVE


def build_heartbeat(snap: VehicleSnapshot) -> Message:
    """Our HEARTBEAT: quadrotor, PX4 autopilot, PX4 packed custom mode."""
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_QUADROTOR,
        mav.MAV_AUTOPILOT_PX4,
        base_mode(snap.mode, snap.armed),
        snap.mode.custom_mode,
        system_status(snap),
        3,
    )


def build_boot_heartbeat() -> Message:
    """The heartbeat sent while the flight computer is still loading (MAV_STATE_BOOT)."""
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_QUADROTOR,
        mav.MAV_AUTOPILOT_PX4,
        mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        0,
        mav.MAV_STATE_BOOT,
        3,
    )


class HeartbeatService:
    """Decides when our heartbeat is due and remembers the last GCS heartbeat."""

    def __init__(self) -> None:
        self._last_sent_s: float | None = None
        self._last_key: tuple | None = None
        self._last_gcs_s: float | None = None

    def due(self, snap: VehicleSnapshot, now_s: float) -> Message | None:
        """Our heartbeat if the period elapsed or armed/mode/state changed.

        Args:
            snap: current vehicle state.
            now_s: wall clock, s.
        """
        key = (snap.armed, snap.mode, system_status(snap))
        last = self._last_sent_s
        periodic = last is None or now_s - last >= HEARTBEAT_PERIOD_S
        changed = key != self._last_key and (last is None or now_s - last >= MIN_GAP_S)
        if not (periodic or changed):
            return None
        self._last_sent_s = now_s
        self._last_key = key
        return build_heartbeat(snap)

    def on_heartbeat(self, msg: Message, sender: Sender, now_s: float) -> None:
        """Note a received HEARTBEAT (only ground stations count; the endpoint drops our own echo)."""
        if msg.type == mav.MAV_TYPE_GCS:
            self._last_gcs_s = now_s

    def gcs_silence_s(self, now_s: float) -> float | None:
        """Wall seconds since the last GCS heartbeat, None if none seen yet."""
        return None if self._last_gcs_s is None else now_s - self._last_gcs_s
