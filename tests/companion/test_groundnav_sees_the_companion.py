"""The companion's real output (ODOMETRY, ESTIMATOR_STATUS, NAMED_VALUE_FLOATs from 191) as groundnav's model reads it.

The same bytes the companion sends, decoded by the ground station beside the autopilot's own
estimate (here the synthetic flight's truth, as ATTITUDE_QUATERNION and LOCAL_POSITION_NED
from component 1): groundnav must place the companion's estimate where its ODOMETRY says,
and find nothing to report when the two agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundnav.config import HealthConfig
from groundnav.link import messages as gcs_wire
from groundnav.model.estimates import rotation_angle_deg
from groundnav.model.health import SOURCE_LABELS, grade_vehicle
from groundnav.model.telemetry import TelemetryStore
from tests.companion.synth_tlog import LinkFaults, make_tlog
from vehicle_sim.companion import publish
from vehicle_sim.companion.link import MAV_COMP_ID_ONBOARD_COMPUTER
from vehicle_sim.companion.offline import run_tlog
from vehicle_sim.companion.pipeline import Pipeline
from vehicle_sim.mavlink.wire import Encoder, mav


def _ingest(store: TelemetryStore, component: int, msgs) -> None:
    enc, parser = Encoder(1, component), gcs_wire.Parser()
    for msg in msgs:
        for got in parser.feed(enc.pack(msg)):
            store.ingest(got, 10.0)


def test_groundnav_places_the_companions_estimate_beside_the_autopilots(tmp_path):
    fl = make_tlog(tmp_path / "f.tlog", LinkFaults(imu_every=5), duration_s=15.0)
    p = Pipeline(profile="sim")
    run_tlog(tmp_path / "f.tlog", p)
    odom = publish.odometry(p, 15_000_000)
    assert odom is not None
    k = min(int(round(p.t_s / 0.004)), len(fl.t_s) - 1)
    q, pos, vel = fl.q_wxyz[k], fl.pos_ned_m[k], fl.vel_ned_mps[k]
    store = TelemetryStore()
    _ingest(store, 1, [
        mav.MAVLink_heartbeat_message(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 1, 0, 4, 3),
        mav.MAVLink_attitude_quaternion_message(15_000, *q, 0, 0, 0, [0, 0, 0, 0]),
        mav.MAVLink_local_position_ned_message(15_000, *pos, *vel),
    ])  # fmt: skip
    _ingest(store, MAV_COMP_ID_ONBOARD_COMPUTER, [odom, *publish.health(p, 15_000_000)])

    snap = store.snapshot(1, 10.0)
    companion = snap.estimate(MAV_COMP_ID_ONBOARD_COMPUTER)
    assert companion.name == "companion" and companion.status is not None
    assert companion.pos_ned_m == pytest.approx((odom.x, odom.y, odom.z), abs=1e-4)
    assert {name.rsplit("_", 1)[0] for name in companion.named_values} <= set(SOURCE_LABELS)
    assert snap.estimator is None  # the companion's ESTIMATOR_STATUS is not the autopilot's

    health = grade_vehicle(snap, HealthConfig())
    (d,) = health.differences
    assert d.horizontal_m == pytest.approx(math.hypot(odom.x - pos[0], odom.y - pos[1]), abs=1e-4)
    assert d.vertical_m == pytest.approx(abs(odom.z - pos[2]), abs=1e-4)
    q_odom = np.array(odom.q) / np.linalg.norm(odom.q)
    assert d.attitude_deg == pytest.approx(rotation_angle_deg(tuple(q_odom), tuple(q)), abs=1e-3)
    assert d.horizontal_m < 0.6 and d.attitude_deg < 2.0  # the companion agrees with the flight
    assert health.agreement.findings == ()
