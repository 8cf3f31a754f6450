import numpy as np
import pytest

from vehicle_sim.autopilot.flight_computer import FlightComputer
from vehicle_sim.autopilot.params import ParamStore
from vehicle_sim.autopilot.status import FlightMode
from vehicle_sim.control.vehicle import VehicleModel
from vehicle_sim.samples import BatterySample, GpsSample, ImuSample

from tests.control.autopilot.harness import HOME, nav_at


class _FixedNav:
    """An estimator stub: a fixed solution, counting the samples it was given."""

    fault_flags = 0

    def __init__(self, pos=(0.0, 0.0, 0.0)) -> None:
        self.nav = nav_at(pos)
        self.samples = 0

    def handle(self, sample) -> None:
        self.samples += 1

    def solution(self):
        return self.nav


def _imu(k: int) -> ImuSample:
    return ImuSample(0.004 * (k + 1), 0.004, np.zeros(3), np.array([0.0, 0.0, -9.8]))


def _gps(t_s: float) -> GpsSample:
    return GpsSample(t_s, t_s - 0.1, HOME.lat_deg, HOME.lon_deg, HOME.alt_amsl_m, np.zeros(3), 3, 12, 0.8, 1.5, 0.2)


def _fc(**params):
    est = _FixedNav()
    return FlightComputer(ParamStore(params), est), est


def test_every_sample_reaches_the_estimator():
    fc, est = _fc()
    fc.handle(_imu(0))
    fc.handle(_gps(0.004))
    assert est.samples == 2
    assert fc.last_gps.fix_type == 3


def test_disarmed_motors_are_off_and_armed_on_the_ground_idle():
    fc, _ = _fc()
    fc.handle(_gps(0.0))
    for k in range(30):
        fc.handle(_imu(k))
    assert np.all(fc.motor_cmd_rad_s == 0.0)
    assert fc.autopilot.arm().accepted
    for k in range(30, 60):
        fc.handle(_imu(k))
    idle = fc.motor_cmd_rad_s
    assert np.all(idle > 0.0) and np.all(idle < VehicleModel().hover_omega_rad_s / 2)


def test_takeoff_spins_the_motors_up_to_climb():
    fc, _ = _fc()
    fc.handle(_gps(0.0))
    fc.handle(_imu(0))
    fc.autopilot.arm()
    fc.autopilot.takeoff()
    for k in range(1, 200):
        fc.handle(_imu(k))
    assert fc.autopilot.mode == FlightMode.TAKEOFF
    assert np.all(fc.motor_cmd_rad_s > VehicleModel().hover_omega_rad_s)


def test_autopilot_runs_at_10_hz():
    fc, _ = _fc()
    calls = []
    update = fc.autopilot.update
    fc.autopilot.update = lambda inp: calls.append(inp.t_s) or update(inp)
    for k in range(250):
        fc.handle(_imu(k))
    assert len(calls) == 10
    assert np.diff(calls) == pytest.approx(0.1)


def test_a_parameter_change_reaches_the_controller():
    fc, _ = _fc()
    fc.params.set("MPC_XY_P", 0.5)
    for k in range(6):
        fc.handle(_imu(k))
    assert fc.controller.gains.pos_p_xy == 0.5


def test_the_navigation_solution_is_fetched_at_50_hz():
    fc, est = _fc()
    calls = []
    solution = est.solution
    est.solution = lambda: calls.append(1) or solution()
    for k in range(250):
        fc.handle(_imu(k))
    assert len(calls) == 50


def test_battery_samples_feed_the_autopilot_not_the_estimator():
    fc, est = _fc()
    fc.handle(_gps(0.0))
    fc.handle(BatterySample(0.1, 15.2, 12.5, 0.8))
    for k in range(30):
        fc.handle(_imu(k))
    assert est.samples == 1 + 30
    battery = fc.autopilot.status().battery
    assert (battery.voltage_v, battery.current_a, battery.remaining) == (15.2, 12.5, 0.8)


def test_a_low_battery_sample_refuses_arming():
    fc, _ = _fc()
    fc.handle(_gps(0.0))
    fc.handle(BatterySample(0.1, 14.0, 0.5, 0.1))
    for k in range(30):
        fc.handle(_imu(k))
    result = fc.autopilot.arm()
    assert not result.accepted and "battery low" in result.reason


def test_a_battery_sample_without_charge_keeps_the_last_known_charge():
    fc, _ = _fc()
    fc.handle(BatterySample(0.1, 16.0, 1.0))  # no fuel gauge yet: no battery state at all
    fc.handle(_imu(0))
    assert fc.autopilot.status().battery is None
    fc.handle(BatterySample(0.2, 15.9, 1.0, 0.7))
    fc.handle(BatterySample(0.3, 15.8, 2.0))
    for k in range(1, 30):
        fc.handle(_imu(k))
    battery = fc.autopilot.status().battery
    assert (battery.voltage_v, battery.current_a, battery.remaining) == (15.8, 2.0, 0.7)


def test_a_non_finite_battery_sample_is_dropped():
    fc, _ = _fc()
    fc.handle(BatterySample(0.1, 16.0, 1.0, 0.9))
    fc.handle(BatterySample(0.2, float("nan"), 1.0, 0.5))
    fc.handle(BatterySample(0.3, 16.0, float("inf"), 0.5))
    for k in range(30):
        fc.handle(_imu(k))
    assert fc.autopilot.status().battery.remaining == 0.9


def test_sample_listeners_see_every_sample_before_the_board_handles_it():
    fc = FlightComputer()
    seen = []
    fc.add_sample_listener(lambda s: seen.append((type(s).__name__, fc.last_gps is s)))
    fc.handle(_imu(0))
    fc.handle(_gps(0.004))
    assert seen == [("ImuSample", False), ("GpsSample", False)]
    assert fc.last_gps is not None
