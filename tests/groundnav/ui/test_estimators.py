"""The TUI on a vehicle with two estimators: the autopilot's (component 1) and a companion's (191)."""

import math

import pytest

from groundnav.config import load_config, with_overrides
from groundnav.link import messages as mav
from groundnav.model.geodesy import geodetic_to_local_ne
from groundnav.station import Station
from groundnav.ui.app import GroundnavApp
from groundnav.ui.commands import CommandError, parse_command
from groundnav.ui.live import LiveSession
from groundnav.ui.screens.health import status_text

from tests.groundnav.link_fake_vehicle import FakeVehicle
from tests.groundnav.ui.test_app import SIZE, type_command
from tests.groundnav.ui.test_plan_screen import until

#: Where the fake vehicle's GLOBAL_POSITION_INT puts it, deg.
LAT_DEG, LON_DEG = 47.3977419, 8.5455938


def autopilot_estimate():
    return [
        mav.make("ATTITUDE", time_boot_ms=1, roll=0.0, pitch=0.0, yaw=0.0, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0),
        mav.make("LOCAL_POSITION_NED", time_boot_ms=1, x=0.0, y=0.0, z=-5.5, vx=0.0, vy=0.0, vz=0.0),
    ]


def companion_estimate(north_m: float, yaw_rad: float):
    q = [math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)]
    return [
        mav.make("ODOMETRY", time_usec=1, frame_id=1, child_frame_id=12, x=north_m, y=0.0, z=-5.5, q=q, vx=0.0,
                 vy=0.0, vz=0.0, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0, pose_covariance=[0.0] * 21,
                 velocity_covariance=[0.0] * 21),
        mav.make("ESTIMATOR_STATUS", time_usec=1, flags=831, vel_ratio=0.1, pos_horiz_ratio=0.1, pos_vert_ratio=0.1,
                 mag_ratio=0.1, hagl_ratio=0.0, tas_ratio=0.0, pos_horiz_accuracy=0.3, pos_vert_accuracy=0.5),
        mav.make("NAMED_VALUE_FLOAT", time_boot_ms=1, name="gps_p_inn", value=0.25),
    ]


def test_the_estimator_command_names_its_choices():
    assert parse_command("estimator companion").name == "companion"
    assert parse_command("estimator 191").name == "191"
    with pytest.raises(CommandError, match="unknown estimator"):
        parse_command("estimator ekf3")


async def test_the_user_picks_the_estimator_and_sees_where_the_two_disagree():
    with FakeVehicle() as vehicle:
        config = with_overrides(load_config(None), link={"url": vehicle.url}, log={"enabled": False},
                                health={"estimator_stale_s": 60.0})  # no staleness under a loaded machine
        session = LiveSession(Station.open(config, log_name="test"))
        app = GroundnavApp(session=session)
        try:
            async with app.run_test(size=SIZE) as pilot:
                assert await until(pilot, lambda: session.sysid is not None)
                companion = mav.Encoder(1, 191)
                for msg in autopilot_estimate():
                    vehicle.send(msg)
                for msg in companion_estimate(north_m=3.0, yaw_rad=0.1):
                    vehicle.send_raw(companion.encode(msg))
                assert await until(pilot, lambda: len(app.snapshot.health.estimators) == 2)
                snap = app.snapshot
                assert snap.status.estimator_source == "autopilot" and snap.attitude.yaw_rad == pytest.approx(0.0)
                assert "The companion and autopilot estimates disagree horizontally: 3.0 m (> 2 m)" in snap.health.findings
                assert snap.status.estimator_grade == "amber"

                await pilot.press("f6")
                assert await until(pilot, lambda: app.snapshot.status.estimator_source == "companion")
                snap = app.snapshot
                assert snap.attitude.yaw_rad == pytest.approx(0.1, abs=1e-6)
                north, east = geodetic_to_local_ne(snap.flight.lat_deg, snap.flight.lon_deg, LAT_DEG, LON_DEG)
                assert (north, east) == (pytest.approx(3.0, abs=0.05), pytest.approx(0.0, abs=0.05))
                assert dict(snap.health.innovations) == {"gps_p_inn": (0.25,)}  # the companion's own
                await type_command(pilot, "screen health")
                text = status_text(app.snapshot.health).plain
                assert "> companion (191) GREEN  horiz 3.0 m  vert 0.0 m  att 5.7 °" in text
                assert "  autopilot (1) " in text

                await type_command(pilot, "estimator autopilot")
                assert await until(pilot, lambda: app.snapshot.status.estimator_source == "autopilot")
                await type_command(pilot, "estimator 42")
                assert app.snapshot.status.estimator_source == "autopilot"  # refused: no such estimator
        finally:
            session.close()
