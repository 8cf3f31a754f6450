"""The project's MAVLink 2 dialect: pymavlink's ``common`` plus the messages it lacks.

groundnav and vehicle-sim talk only MAVLink, so the wire definition is the one
thing they share. The installed pymavlink's ``common`` has no COMPONENT_METADATA
(397), which PX4 answers MAV_CMD_REQUEST_MESSAGE with and QGroundControl and
MAVSDK ask for. ``groundnav.xml`` defines what is missing; ``groundnav_v20`` is
pymavlink's mavgen output for it (committed: nothing is generated at install or
run time; ``generate.py`` regenerates it and a test checks the two agree), and
importing this package registers its messages in ``common``'s decoder table so
the one ``common`` parser both sides use decodes them. A pymavlink whose
``common`` already defines a message keeps its own class.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common

from mavlink_dialect import groundnav_v20 as extra

for _msg_id, _cls in extra.mavlink_map.items():
    common.mavlink_map.setdefault(_msg_id, _cls)

#: COMPONENT_METADATA's message id.
MAVLINK_MSG_ID_COMPONENT_METADATA = extra.MAVLINK_MSG_ID_COMPONENT_METADATA
#: The message class, as registered (the installed common's own when it has one).
MAVLink_component_metadata_message = common.mavlink_map[MAVLINK_MSG_ID_COMPONENT_METADATA]
#: COMP_METADATA_TYPE_GENERAL and _PARAMETER (MAVLink's COMP_METADATA_TYPE enum).
COMP_METADATA_TYPE_GENERAL = 0
COMP_METADATA_TYPE_PARAMETER = 1

__all__ = [
    "MAVLINK_MSG_ID_COMPONENT_METADATA",
    "MAVLink_component_metadata_message",
    "COMP_METADATA_TYPE_GENERAL",
    "COMP_METADATA_TYPE_PARAMETER",
    "common",
]
