"""The closed-loop simulation behind the endpoint: snapshots from the estimate, commands
to the autopilot, and the MAVLink the endpoint makes of them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.mavlink.harness import of_type
from vehicle_sim.autopilot.mission import MissionItem
from vehicle_sim.autopilot.status import LandedState, MavResult
from vehicle_sim.geodesy import Home, geodetic_to_ned, ned_to_geodetic
from vehicle_sim.mavlink.endpoint import Endpoint
from vehicle_sim.flight_vehicle import FlightVehicle
from vehicle_sim.mavlink.px4_modes import Px4Mode
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.wire import Decoder, Encoder, mav
from vehicle_sim.simulate import Simulation


class FakeWall:
    """A wall clock the test moves, so the snapshot cache follows the simulation."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Loop:
    """The flight vehicle behind an endpoint with a GCS link, on a wall clock the test moves."""

    def __init__(self, seed: int) -> None:
        self.wall = FakeWall()
        self.vehicle = FlightVehicle(Simulation(seed=seed), wall_clock=self.wall)
        self.endpoint = Endpoint(self.vehicle, [LinkKind.GCS])
        self.msgs: list = []

    def run(self, seconds: float) -> None:
        """Fly ``seconds`` on, ticking the endpoint every 5th step; what it sends goes to ``msgs``."""
        end = self.vehicle.t_s + seconds
        while self.vehicle.t_s < end:
            self.vehicle.step()
            self.wall.t = self.vehicle.t_s
            if round(self.vehicle.t_s / self.vehicle.step_s) % 5 == 0:
                self.endpoint.tick(self.wall.t)
                for _, data in self.endpoint.drain():
                    self.msgs.extend(Decoder().decode_datagram(data))


@pytest.fixture(scope="module")
def flying():
    """A vehicle that booted on the ground for 3 s, then armed and took off to 5 m."""
    loop = Loop(seed=3)
    vehicle, run = loop.vehicle, loop.run
    record = {"ground": None, "msgs": loop.msgs}
    run(3.0)
    record["ground"] = vehicle.snapshot()
    record["ground_msgs"] = list(record["msgs"])
    record["arm"] = vehicle.arm(False)
    record["takeoff"] = vehicle.takeoff(None)
    run(12.0)
    record["air"] = vehicle.snapshot()
    record["vehicle"] = vehicle
    record["loop"] = loop
    return record


def test_on_the_ground_the_estimate_gives_position_home_and_health_within_3_s(flying):
    snap = flying["ground"]
    assert snap.position_valid and snap.health.gps_ok and snap.health.prearm_ok
    assert snap.landed_state is LandedState.ON_GROUND and not snap.armed
    assert snap.home is not None
    ned = geodetic_to_ned(snap.home.lat_deg, snap.home.lon_deg, snap.home.alt_amsl_m, Home())
    assert math.hypot(ned[0], ned[1]) < 3.0  # the estimate carries the GPS bias


def test_streams_from_the_simulation_carry_health_home_and_aid_sources(flying):
    msgs = flying["ground_msgs"]
    status = of_type(msgs, "SYS_STATUS")[-1]
    needed = mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_PREARM_CHECK | mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    assert status.onboard_control_sensors_health & needed == needed
    assert of_type(msgs, "HOME_POSITION")
    est = of_type(msgs, "ESTIMATOR_STATUS")[-1]
    assert est.flags & 1 and est.pos_horiz_accuracy > 0
    names = {m.name for m in of_type(msgs, "NAMED_VALUE_FLOAT")}
    for src in ("gps_p", "gps_v", "mag", "baro", "flow"):
        assert {f"{src}_tr", f"{src}_inn", f"{src}_ivar"} <= names
    gps = of_type(msgs, "GPS_RAW_INT")[-1]
    assert gps.fix_type >= 3 and gps.satellites_visible > 0


def test_gps_global_origin_is_said_once_when_the_estimator_sets_it_and_again_on_request(flying):
    (origin,) = of_type(flying["ground_msgs"], "GPS_GLOBAL_ORIGIN")  # not a stream: once, when set
    nav = flying["vehicle"].sim.fc.nav
    assert (origin.latitude, origin.longitude) == (round(nav.origin_lat_deg * 1e7), round(nav.origin_lon_deg * 1e7))
    assert origin.altitude == round(nav.origin_alt_m * 1e3)
    endpoint = flying["loop"].endpoint
    ask = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                           mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, 0, 0, 0, 0, 0, 0)
    endpoint.receive(0, Encoder(245, 190).pack(ask), flying["loop"].wall.t)
    answer = [m for _, d in endpoint.drain() for m in Decoder().decode_datagram(d)]
    (again,) = of_type(answer, "GPS_GLOBAL_ORIGIN")
    assert (again.latitude, again.longitude, again.altitude) == (origin.latitude, origin.longitude, origin.altitude)


def test_the_companion_takes_the_vehicles_gps_global_origin_as_its_local_origin(flying):
    from vehicle_sim.companion.reference import AutopilotView

    view = AutopilotView()
    for m in flying["ground_msgs"]:
        if m.get_type() in ("HOME_POSITION", "GPS_GLOBAL_ORIGIN"):
            view.handle(m.get_type(), m)
    nav = flying["vehicle"].sim.fc.nav
    o = view.origin
    assert abs(o.lat_deg - nav.origin_lat_deg) < 1e-7 and abs(o.lon_deg - nav.origin_lon_deg) < 1e-7
    assert abs(o.alt_amsl_m - nav.origin_alt_m) < 1e-3


def test_arm_and_takeoff_reach_mis_takeoff_alt_and_hold(flying):
    assert flying["arm"].accepted and flying["takeoff"].accepted
    snap = flying["air"]
    assert snap.armed and snap.mode is Px4Mode.AUTO_LOITER
    assert snap.landed_state is LandedState.IN_AIR
    assert snap.alt_rel_m == pytest.approx(5.0, abs=0.5)
    texts = [m.text for m in of_type(flying["msgs"], "STATUSTEXT")]
    assert any("Armed" in t for t in texts)
    beats = of_type(flying["msgs"], "HEARTBEAT")
    assert beats[-1].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_a_refused_disarm_is_said_once_in_the_autopilots_words(flying):
    loop = flying["loop"]
    client = Encoder(255, 190)
    disarm = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
    loop.endpoint.receive(0, client.pack(disarm), loop.wall.t)
    start = len(loop.msgs)
    for _, data in loop.endpoint.drain():
        loop.msgs.extend(Decoder().decode_datagram(data))
    loop.run(0.5)
    (ack,) = of_type(loop.msgs[start:], "COMMAND_ACK")
    assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    texts = [m.text for m in of_type(loop.msgs[start:], "STATUSTEXT") if "isarm" in m.text]
    assert texts == ["Disarming denied: not landed"]


def test_modes_the_autopilot_does_not_fly_are_rejected(flying):
    result = flying["vehicle"].set_mode(Px4Mode.POSCTL)
    assert result.result == MavResult.TEMPORARILY_REJECTED and "POSCTL" in result.reason


def test_invalid_mission_is_denied_and_the_old_one_kept(flying):
    vehicle = flying["vehicle"]
    good = (MissionItem.waypoint(0, 32.0601, 118.7901, 5.0, acceptance_radius_m=3.0),)
    assert vehicle.replace_mission(good).accepted
    bad = (MissionItem(seq=0, frame=6, command=16, x=0, y=0, z=5.0),)
    refused = vehicle.replace_mission(bad)
    assert not refused.accepted and refused.result == MavResult.DENIED
    assert vehicle.mission() == good


def test_endpoint_upload_through_the_simulation_is_acked():
    vehicle = FlightVehicle(Simulation(seed=4))
    endpoint = Endpoint(vehicle, [LinkKind.API])
    client = Encoder(245, 190)

    def send(msg):
        endpoint.receive(0, client.pack(msg), 0.0)
        return [m for _, d in endpoint.drain() for m in Decoder().decode_datagram(d)]

    (req,) = of_type(send(mav.MAVLink_mission_count_message(1, 1, 1, 0)), "MISSION_REQUEST_INT")
    item = mav.MAVLink_mission_item_int_message(1, 1, 0, 6, 16, 1, 1, 0, 3, 0, math.nan,
                                                320601000, 1187901000, 5.0, 0)  # fmt: skip
    (ack,) = of_type(send(item), "MISSION_ACK")
    assert req.seq == 0 and ack.type == mav.MAV_MISSION_ACCEPTED
    assert len(vehicle.mission()) == 1


def _fly_without_gcs(heard_gcs: bool) -> Px4Mode:
    """Arm, take off, then 9 s of wall clock with no ground-station heartbeat (link lost after 4 s)."""
    loop = Loop(seed=5)
    vehicle, run = loop.vehicle, loop.run
    assert vehicle.params.set("COM_DL_LOSS_T", 4).ok  # PX4's 10 s default would only make the flight longer
    gcs = Encoder(255, 190)
    run(2.0)
    if heard_gcs:
        loop.endpoint.receive(0, gcs.pack(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), loop.wall.t)
    assert vehicle.arm(False).accepted and vehicle.takeoff(None).accepted
    run(9.0)  # past COM_DL_LOSS_T (4 s) since the heartbeat; NAV_DLL_ACT 2 (return)
    return vehicle.snapshot().mode


def test_link_loss_failsafe_counts_from_the_last_gcs_heartbeat_and_only_after_one():
    assert _fly_without_gcs(heard_gcs=True) in (Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND)
    assert _fly_without_gcs(heard_gcs=False) is Px4Mode.AUTO_LOITER


def test_at_speed_4_a_mode_change_3_wall_seconds_after_arming_still_flies():
    """COM_DISARM_PRFLT (10 s) is a pilot's time to act: wall seconds, not 4x-fast simulated ones."""
    loop = Loop(seed=3)
    loop.run(3.0)
    start_sim, start_wall = loop.vehicle.t_s, loop.wall.t
    speed = 4.0

    def run_at_speed(seconds_sim: float) -> None:
        end = loop.vehicle.t_s + seconds_sim
        while loop.vehicle.t_s < end:
            loop.vehicle.step()
            loop.wall.t = start_wall + (loop.vehicle.t_s - start_sim) / speed

    assert loop.vehicle.arm(False).accepted
    run_at_speed(3.0 * speed)  # 12 simulated s, 3 wall s: past 10 s of simulated time
    snap = loop.vehicle.snapshot()
    assert snap.armed, "auto-disarmed on simulated time"
    assert loop.vehicle.set_mode(Px4Mode.AUTO_TAKEOFF).accepted
    run_at_speed(10.0)
    snap = loop.vehicle.snapshot()
    assert snap.armed and snap.alt_rel_m > 3.0


def test_outside_an_inclusion_fence_sys_status_shows_the_breach_and_arming_is_refused():
    loop = Loop(seed=4)
    loop.run(3.0)
    corners = [(100, 100), (100, 200), (200, 200), (200, 100)]  # the vehicle sits at home, outside
    fence = []
    for seq, (n, e) in enumerate(corners):
        lat, lon, _ = ned_to_geodetic(np.array([n, e, 0.0]), Home())
        fence.append(MissionItem(seq, 0, 5001, 0, 1, 4.0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 0.0, 1))
    assert loop.vehicle.replace_plan_items(mav.MAV_MISSION_TYPE_FENCE, tuple(fence)).accepted
    loop.msgs.clear()
    loop.run(1.5)
    status = of_type(loop.msgs, "SYS_STATUS")[-1]
    bit = mav.MAV_SYS_STATUS_GEOFENCE
    assert status.onboard_control_sensors_present & bit and status.onboard_control_sensors_enabled & bit
    assert not status.onboard_control_sensors_health & bit
    result = loop.vehicle.arm(False)
    assert not result.accepted and "geofence: outside the inclusion fence" in result.reason
    assert loop.vehicle.replace_plan_items(mav.MAV_MISSION_TYPE_FENCE, ()).accepted
    loop.msgs.clear()
    loop.run(1.5)
    assert of_type(loop.msgs, "SYS_STATUS")[-1].onboard_control_sensors_health & bit


def test_highres_imu_at_100_hz_carries_a_new_imu_sample_each_time_at_its_own_time():
    # the companion's stream: the 20 ms snapshot cache once gave at most 50 Hz, under the snapshot's time
    from tests.mavlink.harness import command_long

    wall = FakeWall()
    vehicle = FlightVehicle(Simulation(seed=4), wall_clock=wall)
    endpoint = Endpoint(vehicle, [LinkKind.API])
    ask = command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HIGHRES_IMU, 10_000)
    endpoint.receive(0, Encoder(1, 191).pack(ask), 0.0)
    imu_t_s, sent = {}, []
    while vehicle.t_s < 2.0:
        vehicle.step()
        imu = vehicle.sim.fc.last_imu
        imu_t_s[round(imu.t_s * 1e6)] = imu
        wall.t = vehicle.t_s
        endpoint.tick(wall.t)
        for _, data in endpoint.drain():
            sent += of_type(Decoder().decode_datagram(data), "HIGHRES_IMU")
    late = [m for m in sent if m.time_usec > 1_000_000]
    times = np.array([m.time_usec for m in late])
    assert np.all(np.diff(times) > 0) and 95 <= len(late) <= 101  # 100 Hz over the last second, none repeated
    for m in late:  # the very sample of that time, not the snapshot's older one
        np.testing.assert_allclose([m.xacc, m.ygyro], [imu_t_s[m.time_usec].accel_mps2[0],
                                                       imu_t_s[m.time_usec].gyro_rad_s[1]], rtol=1e-6)
