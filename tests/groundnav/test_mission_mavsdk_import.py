"""Files groundnav writes are read the same way by MAVSDK's own importers.

MAVSDK 4.1's `import_qgroundcontrol_mission_from_string` and
`import_mission_planner_mission_from_string` need a connected system, so a MAVSDK
ground station is connected to a MAVSDK autopilot over loopback UDP.
"""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest
from mavsdk.component_type import ComponentType
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.mission_raw import MissionRaw

from groundnav.formats.plan import format_plan
from groundnav.formats.waypoints import format_waypoints
from groundnav.model.mission import MavCmd, MavFrame, Mission, MissionItem, planned_home, waypoint
from groundnav.protocol.mission import encode_item

pytestmark = pytest.mark.timeout(60)

MISSION = Mission(
    items=(
        MissionItem(command=MavCmd.NAV_TAKEOFF, param4=math.nan, lat_deg=47.3977508, lon_deg=8.5456073, alt_m=15.0),
        waypoint(47.3981713, 8.5459017, 15.0),
        MissionItem(command=MavCmd.DO_CHANGE_SPEED, frame=MavFrame.MISSION, param1=1, param2=8, param3=-1),
        waypoint(47.3983, 8.5465, 20.0, hold_s=2.0, yaw_deg=90.0),
        MissionItem(command=MavCmd.NAV_LAND, lat_deg=47.3977, lon_deg=8.5456, alt_m=0.0),
    ),
    planned_home=planned_home(47.3977508, 8.5456073, 487.9),
)


@pytest.fixture(scope="module")
def mission_raw():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    autopilot = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        gcs.add_any_connection(f"udpin://127.0.0.1:{port}")
        autopilot.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = gcs.first_autopilot(10.0)
        assert system is not None, "MAVSDK autopilot not discovered"
        yield MissionRaw(system)
    finally:
        gcs.destroy()
        autopilot.destroy()


def _fields(msg) -> tuple:
    f32 = [float(np.float32(getattr(msg, n))) for n in ("param1", "param2", "param3", "param4", "z")]
    return (msg.frame, msg.command, msg.autocontinue, msg.x, msg.y, *(None if math.isnan(v) else v for v in f32))


def test_mavsdk_reads_our_plan_as_the_items_we_upload(mission_raw):
    data = mission_raw.import_qgroundcontrol_mission_from_string(format_plan(MISSION))
    got = [_fields(m) for m in data.mission_items]
    sent = [_fields(encode_item(item, seq, 1, 1)) for seq, item in enumerate(MISSION.items)]
    assert got == sent


def test_mavsdk_reads_our_waypoints_with_row_0_as_an_extra_first_item(mission_raw):
    # MAVSDK keeps every row (it treats row 0 as home only for ArduPilot), so it sees the
    # planned home as seq 0 where groundnav keeps it out of the upload.
    data = mission_raw.import_mission_planner_mission_from_string(format_waypoints(MISSION))
    got = [_fields(m) for m in data.mission_items]
    home = encode_item(MISSION.planned_home, 0, 1, 1)
    sent = [_fields(encode_item(item, seq, 1, 1)) for seq, item in enumerate(MISSION.items)]
    assert got == [_fields(home), *sent]
