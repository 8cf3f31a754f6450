"""Frozen telemetry for snapshot and screen tests: a vehicle flying the 30 m loop at 5 m."""

from __future__ import annotations

import math

from groundnav.model.mission import Mission, MissionItem, MavCmd, MavFrame, planned_home, waypoint
from groundnav.ui.mission_edit import local_ne_to_geodetic
from groundnav.ui.views import (
    LINK_OK,
    AttitudeView,
    FlightView,
    HealthView,
    LogLine,
    MapView,
    ParamView,
    RatioView,
    SensorView,
    Snapshot,
    StatusView,
)

HOME = planned_home(32.06, 118.79, 14.0)
CORNERS_NE_M = ((0.0, 0.0), (30.0, 0.0), (30.0, 30.0), (0.0, 30.0))


def loop_mission() -> Mission:
    """Takeoff, the four corners at 5 m with 3 m acceptance, RTL."""
    corners = tuple(waypoint(*local_ne_to_geodetic(n, e, HOME.lat_deg, HOME.lon_deg), 5.0) for n, e in CORNERS_NE_M)
    takeoff = MissionItem(command=MavCmd.NAV_TAKEOFF, frame=MavFrame.GLOBAL_RELATIVE_ALT, alt_m=5.0)
    rtl = MissionItem(command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION)
    return Mission(items=(takeoff, *corners, rtl), planned_home=HOME)


def flying_snapshot() -> Snapshot:
    """The vehicle between corners 2 and 3, healthy except a high GPS ratio."""
    track = tuple((min(30.0, t), max(0.0, t - 30.0)) for t in (i * 1.0 for i in range(0, 46)))
    return Snapshot(
        status=StatusView(
            link_state=LINK_OK, link_loss_pct=1.2, heartbeat_age_s=0.3, mode="MISSION", armed=True,
            gps_fix_type=3, satellites=14, battery_v=15.9, battery_pct=71.0, estimator_grade="amber",
            wp_current=3, wp_total=6, wp_dist_m=14.6, flight_time_s=83.0,
        ),
        attitude=AttitudeView(roll_rad=math.radians(8.0), pitch_rad=math.radians(-4.0), yaw_rad=math.radians(90.0)),
        flight=FlightView(lat_deg=32.0602698, lon_deg=118.7901623, alt_rel_m=5.02, alt_amsl_m=19.0,
                          groundspeed_mps=2.0, climb_mps=0.0, landed_state="IN_AIR"),
        map=MapView(vehicle_ne_m=(30.0, 15.4), heading_rad=math.radians(90.0), track_ne_m=track,
                    home_lat_deg=HOME.lat_deg, home_lon_deg=HOME.lon_deg, current_wp=2),
        health=HealthView(
            grade="amber",
            ratios=(RatioView("Vertical position", 0.2, "pos_vert_ratio 0.20", "green"),
                    RatioView("Magnetometer", 0.05, "mag_tr 0.05  mag_ratio 0.04", "green"),
                    RatioView("Baro height", 0.12, "baro_tr 0.12", "green"),
                    RatioView("GPS position", 0.74, "gps_p_tr 0.74", "amber"), RatioView("Optical flow", 1.35, "flow_tr 1.35", "red")),
            flags=("attitude valid", "horizontal velocity valid", "absolute horizontal position valid"),
            findings=("Optical flow rejected: test ratio 1.4", "GPS position innovation high: test ratio 0.74"),
            sensors=(SensorView("Gyro", True, True, True), SensorView("GPS", True, True, True),
                     SensorView("Optical flow", True, True, False), SensorView("Laser position", False, False, False)),
            vibration_mps2=(4.1, 3.9, 12.5),
            vibration_grades=("green", "green", "green"),
            clipping=(0, 0, 2),
            arming_reasons=("Arming denied: GPS fix too low",),
            innovations=(("gps_p_inn", tuple(math.sin(i / 5.0) for i in range(60))),
                         ("baro_inn", tuple(0.3 * math.cos(i / 7.0) for i in range(60)))),
        ),
        message_count=2,
        messages=(LogLine(12.0, 6, "Takeoff detected"), LogLine(30.5, 4, "GPS position innovation high")),
        params=(ParamView("MIS_TAKEOFF_ALT", 5.0), ParamView("MPC_XY_CRUISE", 2.0, min_value=0.5, max_value=20.0),
                ParamView("NAV_ACC_RAD", 3.0, min_value=0.5, max_value=50.0), ParamView("COM_RC_LOSS_T", 5.0),
                ParamView("SYS_AUTOSTART", 4001.0, is_int=True)),
        params_expected=5,
    )
