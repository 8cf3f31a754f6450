"""ODOMETRY / ESTIMATOR_STATUS / NAMED_VALUE_FLOAT from the pipeline, and the link's requests."""

from __future__ import annotations

import numpy as np

from tests.companion.synth_tlog import LinkFaults, make_tlog
from vehicle_sim.companion import publish
from vehicle_sim.companion.link import MAV_COMP_ID_ONBOARD_COMPUTER, STREAMS, AutopilotLink
from vehicle_sim.companion.offline import run_tlog
from vehicle_sim.companion.pipeline import Pipeline
from vehicle_sim.mavlink.wire import Decoder, Encoder, mav


def test_odometry_is_about_the_autopilots_origin_with_the_filters_covariance(tmp_path):
    fl = make_tlog(tmp_path / "f.tlog", LinkFaults(imu_every=5), duration_s=15.0)
    p = Pipeline(profile="sim")
    run_tlog(tmp_path / "f.tlog", p)
    odom = publish.odometry(p, 123_456)
    assert odom is not None
    assert (odom.frame_id, odom.child_frame_id) == (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD)
    assert odom.estimator_type == mav.MAV_ESTIMATOR_TYPE_VIO and odom.reset_counter == 0
    k = min(int(round(p.t_s / 0.004)), len(fl.t_s) - 1)
    assert np.hypot(odom.x - fl.pos_ned_m[k, 0], odom.y - fl.pos_ned_m[k, 1]) < 0.6
    q = np.array(odom.q)
    assert abs(np.dot(q, fl.q_wxyz[k])) > np.cos(np.radians(2.0) / 2)  # within 2 degrees
    pose = np.array(odom.pose_covariance)
    assert np.all(np.isfinite(pose)) and pose[0] > 0 and np.all(np.isfinite(odom.velocity_covariance))
    # velocity in the child frame: body FRD, so its norm is the NED speed's
    assert abs(np.linalg.norm([odom.vx, odom.vy, odom.vz]) - np.linalg.norm(fl.vel_ned_mps[k])) < 0.5
    wire = Encoder(1, MAV_COMP_ID_ONBOARD_COMPUTER).pack(odom)  # packs: every field in range
    (back,) = Decoder().decode_datagram(wire)
    assert back.get_type() == "ODOMETRY"
    names = {m.name for m in publish.health(p, 1000) if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert {"gps_p_tr", "mag_tr", "baro_tr"} <= names
    assert publish.health(p, 1000)[0].get_type() == "ESTIMATOR_STATUS"


def test_no_odometry_before_the_filter_has_aligned():
    assert publish.odometry(Pipeline(profile="sim"), 0) is None


def _heartbeat(sysid: int):
    msg = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 0, 0, 4, 3)
    (m,) = Decoder().decode_datagram(Encoder(sysid, 1).pack(msg))
    return m


def test_the_link_heartbeats_as_191_of_the_autopilots_system_and_requests_every_stream():
    link = AutopilotLink()
    first = link.due(0.0)
    assert [m.get_type() for m in first] == ["HEARTBEAT"]  # a udpout link speaks first
    link.on_message(_heartbeat(7), 0.5)
    out = link.due(1.5)
    (hb,) = [m for m in out if m.get_type() == "HEARTBEAT"]
    assert hb.type == mav.MAV_TYPE_ONBOARD_CONTROLLER
    (back,) = Decoder().decode_datagram(link.pack(hb))
    assert (back.get_srcSystem(), back.get_srcComponent()) == (7, 191)
    requests = {m.param1: m.param2 for m in out if m.get_type() == "COMMAND_LONG"}
    assert all(m.target_system == 7 for m in out if m.get_type() == "COMMAND_LONG")
    assert len(requests) == len(STREAMS)
    assert requests[mav.MAVLINK_MSG_ID_HIGHRES_IMU] <= 1e6 / 100  # >= 100 Hz asked
    # silent for long: heard again -> every stream asked for again
    link.on_message(_heartbeat(7), 10.0)
    again = [m for m in link.due(10.1) if m.get_type() == "COMMAND_LONG"]
    assert len(again) == len(STREAMS)
    assert any("heard again" in e for e in link.events)
