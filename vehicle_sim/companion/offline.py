"""``--replay FILE.tlog``: the live pipeline on a recorded log, as fast as it runs.

Only the autopilot's own messages are fed (component 1 of the system that
heartbeats as a vehicle); a tlog also holds the ground station's and the
companion's traffic. Nothing here reads a clock, so every run gives the same
estimate history.
"""

from __future__ import annotations

from dataclasses import dataclass

from vehicle_sim.companion.pipeline import Pipeline
from vehicle_sim.companion.tlog import read_tlog

MAV_COMP_ID_AUTOPILOT1 = 1
_NOT_A_VEHICLE = {6, 18}  # MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER


@dataclass(frozen=True, slots=True)
class OfflineRun:
    """What a tlog replay did.

    Attributes:
        system_id: the autopilot's, or None when the log has no vehicle heartbeat.
        messages: the autopilot's messages fed.
        undecodable: records that could not be decoded.
        span_s: log time between the first and last record, s.
    """

    system_id: int | None
    messages: int
    undecodable: int
    span_s: float


def autopilot_system(msgs: list) -> int | None:
    """The system id of the first vehicle heartbeat from an autopilot component."""
    for _, m in msgs:
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == MAV_COMP_ID_AUTOPILOT1 \
                and m.type not in _NOT_A_VEHICLE:
            return m.get_srcSystem()
    return None


def run_tlog(path, pipeline: Pipeline) -> OfflineRun:
    """Feed a tlog's autopilot messages to `pipeline`.

    Raises:
        tlog.TlogError: the file is not a readable tlog.
    """
    msgs, bad = read_tlog(path)
    sysid = autopilot_system(msgs)
    fed = 0
    for _, m in msgs:
        if m.get_srcComponent() == MAV_COMP_ID_AUTOPILOT1 and (sysid is None or m.get_srcSystem() == sysid):
            pipeline.handle(m)
            fed += 1
    return OfflineRun(sysid, fed, bad, msgs[-1][0] - msgs[0][0])
