from vehicle_sim.autopilot.status import (
    BatteryState,
    EventKind,
    FlightMode,
    LandedState,
    MavResult,
    MissionState,
)
from vehicle_sim.control.guidance import GoalKind

from tests.control.autopilot.harness import Harness


def test_arming_is_refused_without_gps_fix_with_the_reason():
    h = Harness()
    h.gps = False
    h.tick()
    result = h.ap.arm()
    assert result.result == MavResult.TEMPORARILY_REJECTED
    assert "GPS" in result.reason
    assert not h.ap.armed
    assert h.ap.status().arm_refusal == "no GPS 3D fix"


def test_arming_is_refused_while_the_estimator_is_invalid():
    h = Harness()
    h.valid = False
    h.tick()
    assert "attitude" in h.ap.arm().reason


def test_arming_sets_home_and_is_idempotent():
    h = Harness()
    h.pos = (1.0, 2.0, 0.0)
    h.tick()
    assert h.ap.arm().accepted and h.ap.arm().accepted
    assert h.ap.status().home.pos_ned_m == (1.0, 2.0, 0.0)


def test_takeoff_climbs_to_mis_takeoff_alt_then_holds():
    h = Harness()
    h.tick()
    h.ap.arm()
    h.ap.takeoff()
    assert h.ap.mode == FlightMode.TAKEOFF
    assert h.ap.landed_state == LandedState.TAKEOFF
    assert h.ap.goal.target_ned_m[2] == -5.0
    h.fly_to_goal()
    assert h.ap.mode == FlightMode.HOLD
    assert h.ap.landed_state == LandedState.IN_AIR


def test_disarm_is_refused_in_the_air_unless_forced():
    h = Harness()
    h.airborne()
    assert h.ap.disarm().result == MavResult.TEMPORARILY_REJECTED
    assert h.ap.disarm(force=True).accepted


def test_landing_is_detected_and_disarms_after_com_disarm_land():
    h = Harness(COM_DISARM_LAND=2.0)
    h.airborne()
    h.ap.land()
    assert h.ap.goal.kind == GoalKind.LAND
    h.pos = (0.0, 0.0, 0.0)
    h.thrust = 0.6
    h.tick(12)
    assert h.ap.landed_state == LandedState.ON_GROUND and h.ap.armed
    h.tick(21)
    assert not h.ap.armed
    assert EventKind.LANDED in h.kinds() and EventKind.DISARMED in h.kinds()


def test_armed_without_takeoff_disarms_after_com_disarm_prflt():
    h = Harness(COM_DISARM_PRFLT=3.0)
    h.tick()
    h.ap.arm()
    h.tick(31)
    assert not h.ap.armed


def test_gps_loss_holds_then_lands_after_the_timeout():
    h = Harness(COM_POS_FS_DELAY=1, COM_GPS_LOSS_T=5.0)
    h.airborne()
    h.ap.set_mode(FlightMode.TAKEOFF)
    h.gps = False
    h.tick(12)
    assert h.ap.mode == FlightMode.HOLD
    assert "gps_lost" in h.ap.status().failsafe
    assert h.ap.rtl().result == MavResult.TEMPORARILY_REJECTED
    h.tick(50)
    assert h.ap.mode == FlightMode.LAND


def test_gps_regained_before_the_timeout_cancels_the_landing():
    h = Harness(COM_POS_FS_DELAY=1, COM_GPS_LOSS_T=5.0)
    h.airborne()
    h.gps = False
    h.tick(15)
    h.gps = True
    h.tick(60)
    assert h.ap.mode == FlightMode.HOLD
    assert h.ap.status().failsafe == ()


def test_unhealthy_estimator_lands():
    h = Harness(COM_EST_FS_T=1.0)
    h.airborne()
    h.estimator_ok = False
    h.tick(5)
    assert h.ap.mode == FlightMode.HOLD
    h.tick(7)
    assert h.ap.mode == FlightMode.LAND
    assert "estimator_unhealthy" in h.ap.status().failsafe


def test_link_loss_returns_per_nav_dll_act():
    h = Harness(COM_DL_LOSS_T=5, NAV_DLL_ACT=2)
    h.airborne()
    h.ap.on_gcs_heartbeat()
    h.tick(40)
    assert h.ap.mode == FlightMode.HOLD
    h.tick(20)
    assert h.ap.mode == FlightMode.RTL
    assert "link_lost" in h.ap.status().failsafe


def test_link_loss_action_zero_only_warns():
    h = Harness(COM_DL_LOSS_T=5, NAV_DLL_ACT=0)
    h.airborne()
    h.ap.set_gcs_silence(0.0)
    h.tick(60)
    assert h.ap.mode == FlightMode.HOLD
    assert EventKind.WARNING in h.kinds()


def test_no_link_failsafe_without_a_ground_station():
    h = Harness(COM_DL_LOSS_T=5)
    h.airborne()
    h.tick(100)
    assert h.ap.mode == FlightMode.HOLD


def test_battery_critical_returns_and_emergency_lands():
    h = Harness(COM_LOW_BAT_ACT=3)
    h.airborne()
    h.battery = BatteryState(14.0, 20.0, 0.12)
    h.tick()
    assert h.ap.mode == FlightMode.HOLD and EventKind.WARNING in h.kinds()
    h.battery = BatteryState(13.8, 20.0, 0.06)
    h.tick()
    assert h.ap.mode == FlightMode.RTL
    h.battery = BatteryState(13.5, 20.0, 0.04)
    h.tick()
    assert h.ap.mode == FlightMode.LAND


def test_battery_action_land():
    h = Harness(COM_LOW_BAT_ACT=2)
    h.airborne()
    h.battery = BatteryState(13.8, 20.0, 0.06)
    h.tick()
    assert h.ap.mode == FlightMode.LAND


def test_arming_is_refused_with_a_low_battery():
    h = Harness()
    h.battery = BatteryState(13.8, 1.0, 0.1)
    h.tick()
    assert "battery" in h.ap.arm().reason


def test_rtl_climbs_returns_and_lands_at_home():
    h = Harness(RTL_RETURN_ALT=10.0)
    h.airborne()
    h.pos = (20.0, 5.0, -5.0)
    h.tick()
    assert h.ap.rtl().accepted
    assert h.ap.goal.target_ned_m == (20.0, 5.0, -10.0)
    h.fly_to_goal()
    assert h.ap.goal.target_ned_m == (0.0, 0.0, -10.0)
    h.fly_to_goal(2)
    assert h.ap.goal.kind == GoalKind.LAND
    assert h.ap.goal.target_ned_m[:2] == (0.0, 0.0)


def test_rtl_on_the_ground_is_refused():
    h = Harness()
    h.tick()
    h.ap.arm()
    assert h.ap.rtl().result == MavResult.TEMPORARILY_REJECTED


def test_mission_mode_without_a_mission_is_refused():
    h = Harness()
    h.tick()
    result = h.ap.set_mode(FlightMode.MISSION)
    assert not result.accepted and "mission" in result.reason
    assert h.ap.status().mission_state == MissionState.NO_MISSION


def test_landing_is_detected_when_the_height_stops_changing_despite_a_stuck_velocity():
    # Baro-only height after a GPS loss: the estimate can keep reporting the descent
    # rate on the ground; no height change for 2 s while landing means touchdown.
    h = Harness()
    h.airborne()
    h.ap.land()
    h.pos = (0.0, 0.0, 0.4)
    h.vel = (0.0, 0.0, 0.5)
    h.tick(25)
    assert h.ap.landed_state == LandedState.ON_GROUND


def test_a_steady_descent_is_not_a_landing():
    h = Harness()
    h.airborne(10.0)
    h.ap.land()
    h.vel = (0.0, 0.0, 0.5)
    for _ in range(80):
        h.pos = (0.0, 0.0, h.pos[2] + 0.05)
        h.tick()
    assert h.ap.in_air
