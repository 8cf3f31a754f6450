"""The vehicle's receive path under hypothesis-built messages addressed to it (issue 21, "Suites").

`test_robustness.py` covers noise, bit flips, cut frames and random payloads; here every
field of every message type the vehicle handles is drawn (NaN, inf, extreme integers,
any text bytes), addressed to the vehicle so that it reaches the handlers.
"""

from __future__ import annotations

import math
import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz_frames import message, random_datagrams, random_valid_frames
from tests.mavlink.harness import API, GCS, Harness, of_type
from vehicle_sim.mavlink.wire import mav

_COMMANDS = st.sampled_from([
    mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_MISSION_START, mav.MAV_CMD_DO_SET_MISSION_CURRENT,
    mav.MAV_CMD_DO_REPOSITION, mav.MAV_CMD_DO_CHANGE_SPEED, mav.MAV_CMD_REQUEST_MESSAGE,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mav.MAV_CMD_GET_HOME_POSITION, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
    mav.MAV_CMD_GET_MESSAGE_INTERVAL,
])  # fmt: skip
_US = {"target_system": 1, "target_component": st.sampled_from([0, 1])}
_PARAM_NAMES = st.sampled_from([b"MIS_TAKEOFF_ALT", b"MPC_XY_VEL_MAX", b"NAV_DLL_ACT", b"COM_DISARM_LAND", b"X" * 16])
HANDLED = st.one_of(
    message("COMMAND_LONG", command=_COMMANDS, **_US),
    message("COMMAND_INT", command=_COMMANDS, **_US),
    message("MISSION_COUNT", mission_type=st.sampled_from([0, 1, 2, 255]), **_US),
    message("MISSION_ITEM_INT", mission_type=0, **_US),
    message("MISSION_ITEM", mission_type=0, **_US),
    message("MISSION_REQUEST_INT", **_US),
    message("MISSION_REQUEST_LIST", **_US),
    message("MISSION_ACK", **_US),
    message("MISSION_CLEAR_ALL", **_US),
    message("MISSION_SET_CURRENT", **_US),
    message("PARAM_SET", param_id=_PARAM_NAMES, **_US),
    message("PARAM_REQUEST_READ", param_id=_PARAM_NAMES, **_US),
    message("PARAM_REQUEST_LIST", **_US),
    message("SET_MODE", target_system=1),
    message("TIMESYNC"),
    message("PING"),
    message("HEARTBEAT"),
)


def _assert_alive(h: Harness) -> None:
    stats = h.endpoint.stats
    assert stats.handler_errors == 0 and stats.encode_errors == 0
    out = h.advance(1.1, step_s=0.05, link=None)
    assert of_type(out, "HEARTBEAT")
    assert all(math.isfinite(v) for m in of_type(out, "GLOBAL_POSITION_INT") for v in (m.lat, m.lon, m.alt))
    pong = of_type(h.send(mav.MAVLink_ping_message(77, 9, 0, 0)), "PING")
    assert pong and pong[0].seq == 9


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(msgs=st.lists(HANDLED, min_size=1, max_size=6), link=st.sampled_from([API, GCS]))
def test_hypothesis_fields_of_every_handled_type_never_break_the_vehicle(msgs, link):
    h = Harness()
    for msg in msgs:
        h.send(msg, link)
        h.advance(0.05, link=None)
    _assert_alive(h)


def test_random_datagrams_and_valid_frames_of_every_type_addressed_to_the_vehicle():
    h = Harness()
    rng = random.Random(21)
    frames = list(random_datagrams(rng, 3000)) + list(random_valid_frames(rng, 7000, sysids=(2, 245, 255)))
    rng.shuffle(frames)
    for i, data in enumerate(frames):
        h.endpoint.receive(i % 2, data, h.now_s)
        if i % 200 == 0:
            h.advance(0.02, link=None)
    h.collect(None)
    assert h.endpoint.stats.frames_ok > 5000 and h.endpoint.stats.frames_bad > 1000
    _assert_alive(h)
