"""AUTOPILOT_VERSION: who we are and which protocol features we speak.

MAVSDK checks one capability bit, MISSION_INT: without it every mission
transfer fails locally. The fence and rally bits tell QGC to transfer those
lists too (`mission.py` stores them); FTP is read-only (`ftp.py`: the
parameter metadata).
"""

from __future__ import annotations

from vehicle_sim import __version__
from vehicle_sim.mavlink.wire import Message, mav

CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_FTP
)
#: Shown by MAVSDK Info as the vendor (0x26AC = 3D Robotics, as PX4 SITL reports).
VENDOR_ID = 0x26AC
PRODUCT_ID = 0x0010
#: Board UID: constant so clients recognise the same vehicle across runs.
UID = 0x67726E64_76736D31  # "grndvsm1"
FW_TYPE_RELEASE = 255


def flight_sw_version(version: str = __version__) -> int:
    """``major<<24 | minor<<16 | patch<<8 | type`` from a ``"X.Y.Z"`` string."""
    parts = [int(p) for p in (version.split(".") + ["0", "0", "0"])[:3]]
    major, minor, patch = (min(max(p, 0), 255) for p in parts)
    return (major << 24) | (minor << 16) | (patch << 8) | FW_TYPE_RELEASE


def build_autopilot_version() -> Message:
    """The AUTOPILOT_VERSION message."""
    return mav.MAVLink_autopilot_version_message(
        CAPABILITIES,
        flight_sw_version(),
        0,
        0,
        0,
        [0] * 8,
        [0] * 8,
        [0] * 8,
        VENDOR_ID,
        PRODUCT_ID,
        UID,
        [0] * 18,
    )
