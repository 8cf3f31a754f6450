"""``--nav external``: the flight computer flies on a companion's ODOMETRY, with a wall-clock fallback.

The selector on a stub estimator (switching, timeout on the wall clock, carrying
a pose forward), the ODOMETRY checks, and the closed loop flying on a companion
whose pose is truth, then truth shifted 3 m north: the vehicle moves 3 m south,
then, when the companion stops, falls back to its own estimate within 0.5 s
of wall clock and holds there, in the air.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.mavlink.harness import API, Harness
from vehicle_sim.autopilot.nav_source import BLEND_S, ExternalPose, NavSelector
from vehicle_sim.mavlink.endpoint import Endpoint
from vehicle_sim.flight_vehicle import FlightVehicle
from vehicle_sim.mavlink.odometry import external_pose
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.wire import Decoder, Encoder, mav
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.quat import quat_from_euler
from vehicle_sim.simulate import Simulation

_Z = np.zeros(3)
TAKEOFF_ALT_M = 5.0  # MIS_TAKEOFF_ALT's default


def _own(pos=(0.0, 0.0, 0.0), yaw=0.0, t_s=0.0) -> NavSolution:
    return NavSolution(t_s, np.array(pos, float), np.array([1.0, 0, 0]), quat_from_euler(0, 0, yaw), _Z, _Z,
                       0.5, 0.8, True, True, True, True, 32.0, 118.0, 20.0)


class _StubEstimator:
    def __init__(self) -> None:
        self.now = _own()

    def solution(self) -> NavSolution:
        return self.now


def _pose(pos=(10.0, 0.0, -5.0), yaw=0.0) -> ExternalPose:
    return ExternalPose(np.array(pos, float), np.array([2.0, 0, 0]), quat_from_euler(0, 0, yaw), 0.1, 0.2)


def test_the_selector_flies_on_the_pose_after_5_fresh_ones_and_falls_back_after_half_a_wall_second():
    est = _StubEstimator()
    sel = NavSelector(est)
    said = []
    for k in range(5):
        assert sel.solution() is est.now
        sel.on_pose(_pose(), 0.03 * k)
        said.append(sel.update(0.03 * k))
    assert said[:4] == [None] * 4 and said[4] == "Nav: flying on the companion's ODOMETRY (own estimate monitoring)" \
        " (11.2 m apart)"
    assert np.allclose(sel.solution().pos_ned_m, (0.0, 0.0, 0.0))  # no step: the 11.2 m are blended out...
    est.now = _own(t_s=BLEND_S / 2)
    assert np.allclose(sel.solution().pos_ned_m, (5.0, 0.0, -2.5))
    est.now = _own(t_s=BLEND_S)  # ...over BLEND_S
    assert np.allclose(sel.solution().pos_ned_m, (10.0, 0.0, -5.0)) and sel.solution().pos_horiz_accuracy_m == 0.1
    assert sel.update(0.12 + 0.5) is None  # 0.5 s after the last pose: still fresh
    text = sel.update(0.12 + 0.51)
    assert "lost" in text and not sel.external
    est.now = _own(t_s=2 * BLEND_S)
    assert sel.solution() is est.now
    for k in range(4):  # one pose is not recovery; 5 in a row are
        sel.on_pose(_pose(), 1.0 + 0.03 * k)
        assert sel.update(1.0 + 0.03 * k) is None
    sel.on_pose(_pose(), 1.2)
    assert "flying on the companion" in sel.update(1.2)


def test_between_poses_the_selector_carries_the_pose_forward_by_what_the_own_estimate_did():
    est = _StubEstimator()
    sel = NavSelector(est, recover_messages=1)
    sel.on_pose(_pose(yaw=math.radians(30)), 0.0)
    sel.update(0.0)
    est.now = _own(pos=(0.4, -0.2, 0.1), yaw=math.radians(5), t_s=BLEND_S)  # moved and turned since the pose
    s = sel.solution()
    assert np.allclose(s.pos_ned_m, (10.4, -0.2, -4.9))
    assert np.allclose(s.q_wxyz, quat_from_euler(0, 0, math.radians(35)))
    assert s.origin_lat_deg == 32.0 and s.healthy  # the origin and biases are the own estimate's


def _odometry(**changes):
    fields = dict(time_usec=1, frame_id=mav.MAV_FRAME_LOCAL_NED, child_frame_id=mav.MAV_FRAME_BODY_FRD, x=1.0,
                  y=2.0, z=-3.0, q=list(quat_from_euler(0, 0, math.pi / 2)), vx=1.0, vy=0.0, vz=0.0,
                  rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0, pose_covariance=[0.04] + [0.0] * 20,
                  velocity_covariance=[0.0] * 21, reset_counter=0, estimator_type=mav.MAV_ESTIMATOR_TYPE_VIO,
                  quality=100)  # fmt: skip
    fields.update(changes)
    return mav.MAVLink_odometry_message(**fields)


def test_odometry_velocity_in_body_frd_is_rotated_to_ned_and_bad_ones_are_refused_with_the_reason():
    pose, why = external_pose(_odometry())
    assert why == "" and np.allclose(pose.vel_ned_mps, (0.0, 1.0, 0.0), atol=1e-9)  # facing east
    assert np.allclose(pose.pos_ned_m, (1.0, 2.0, -3.0))
    for changes, reason in (({"frame_id": mav.MAV_FRAME_BODY_FRD}, "frames"), ({"quality": -1}, "quality"),
                            ({"x": math.nan}, "non-finite"), ({"q": [0.5, 0, 0, 0]}, "norm")):  # fmt: skip
        pose, why = external_pose(_odometry(**changes))
        assert pose is None and reason in why


def test_only_a_member_of_this_vehicle_is_flown_on_and_a_refusal_is_said_once():
    h = Harness()
    h.client = Encoder(245, 191)  # another system's companion
    h.send(_odometry())
    assert h.vehicle.poses == []
    h.client = Encoder(1, 191)
    h.send(_odometry())
    assert len(h.vehicle.poses) == 1
    texts = [m.text for m in h.send(_odometry(quality=-1), API) + h.send(_odometry(x=math.nan), API)
             if m.get_type() == "STATUSTEXT"]  # fmt: skip
    assert "".join(texts) == "Nav: companion ODOMETRY refused: quality -1 (the sender's estimate failed)"
    assert h.endpoint.stats.odometry_refused == 2


class _Companion:
    """The vehicle behind an endpoint, a fake wall clock, and a companion sending truth shifted by `offset`."""

    def __init__(self, offset_ned_m) -> None:
        self.wall = 0.0
        self.vehicle = FlightVehicle(Simulation(seed=2), wall_clock=lambda: self.wall, nav="external")
        self.endpoint = Endpoint(self.vehicle, [LinkKind.API])
        self.encoder = Encoder(1, 191)
        self.offset = np.asarray(offset_ned_m, float)
        self.sending = True
        self.texts: list[tuple[float, str]] = []
        self.last_sent_wall = -math.inf

    def run(self, seconds: float, wall_per_sim: float = 1.0) -> None:
        sim = self.vehicle.sim
        for k in range(int(round(seconds / 0.004))):
            self.vehicle.step()
            self.wall += 0.004 * wall_per_sim
            if k % 8 == 0 and self.sending and sim.fc.nav.origin_lat_deg is not None:  # ~31 Hz
                self.endpoint.receive(0, self.encoder.pack(self._odometry()), self.wall)
                self.last_sent_wall = self.wall
            if k % 5 == 0:
                self.endpoint.tick(self.wall)
                for _, data in self.endpoint.drain():
                    for m in Decoder().decode_datagram(data):
                        if m.get_type() == "STATUSTEXT":
                            self.texts.append((self.wall, m.text))

    def _odometry(self):
        sim = self.vehicle.sim
        truth = sim.world.truth
        pos = truth.pos_ned_m - sim.nav_origin_ned_m + self.offset
        return _odometry(x=pos[0], y=pos[1], z=pos[2], q=list(truth.q_wxyz), vx=truth.vel_ned_mps[0],
                         vy=truth.vel_ned_mps[1], vz=truth.vel_ned_mps[2], child_frame_id=mav.MAV_FRAME_LOCAL_NED)


@pytest.fixture(scope="module")
def flown():
    c = _Companion(offset_ned_m=(0.0, 0.0, 0.0))
    c.run(3.0)
    assert c.vehicle.arm(False).accepted and c.vehicle.takeoff(None).accepted
    c.run(10.0)
    truth = c.vehicle.sim.world.truth
    record = {"held": truth.pos_ned_m.copy(), "texts_before": list(c.texts)}
    c.offset = np.array([3.0, 0.0, 0.0])  # the companion now says the vehicle is 3 m further north
    c.run(6.0)
    record["shifted"] = c.vehicle.sim.world.truth.pos_ned_m.copy()
    c.sending = False
    t_stop = c.last_sent_wall
    c.run(4.0, wall_per_sim=0.25)  # simulated 4x faster than the wall clock: the timeout is wall time
    record["fallback"] = [(t - t_stop, text) for t, text in c.texts if "lost" in text]
    c.run(8.0)
    record["after"] = c.vehicle.sim.world.truth
    record["snap"] = c.vehicle.snapshot()
    fc = c.vehicle.sim.fc
    record["own_vs_setpoint"] = fc.estimator.solution().pos_ned_m - fc.guidance.p_sp_ned_m
    return record


def test_flying_on_the_companions_pose_a_3_m_step_in_it_moves_the_vehicle_3_m(flown):
    assert any("flying on the companion" in text for _, text in flown["texts_before"])
    assert -flown["held"][2] == pytest.approx(TAKEOFF_ALT_M, abs=0.7)
    moved = flown["shifted"] - flown["held"]
    assert moved[0] == pytest.approx(-3.0, abs=0.5) and abs(moved[1]) < 0.5 and abs(moved[2]) < 0.5


def test_when_the_companion_stops_the_vehicle_falls_back_within_half_a_wall_second_and_holds(flown):
    (dt, _), = flown["fallback"]
    assert 0.5 <= dt <= 0.5 + 0.05  # of the last ODOMETRY, whatever the simulation speed
    truth = flown["after"]
    # back on its own estimate, holding its setpoint: near the point it held before the companion's step
    # (the own estimate carries the GPS receiver's error, about a metre), in the air
    assert np.linalg.norm(flown["own_vs_setpoint"]) < 0.3
    assert np.linalg.norm(truth.pos_ned_m - flown["held"]) < 2.0 and not truth.on_ground
    assert np.linalg.norm(truth.vel_ned_mps) < 0.5 and flown["snap"].armed
