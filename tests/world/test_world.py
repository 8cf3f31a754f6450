"""The World contract: sample ordering and windows, determinism, truth, robustness."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vehicle_sim.samples import BaroSample, BatterySample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample
from vehicle_sim.scenario import Scenario
from vehicle_sim.world.sensors.imu import ImuConfig
from vehicle_sim.world.wind import WindConfig
from vehicle_sim.world.world import InitialState, World, WorldConfig

BREEZE = Scenario(name="breeze", wind=WindConfig(mean_speed_mps=2.0, turbulence="dryden"))


def _flight(world: World, t_end: float, chunk_s: float = 0.004) -> list:
    h = world.airframe.hover_omega_rad_s
    out = []
    n = int(round(t_end / chunk_s))
    for i in range(1, n + 1):
        # A command that varies per tick, so the chunking matters to the physics only through the ZOH.
        out += world.advance(i * chunk_s, [h * 1.05, h * 1.05, h * 1.04, h * 1.04])
    return out


def _key(s) -> tuple:
    return tuple(np.atleast_1d(v).tobytes() if isinstance(v, np.ndarray) else v for v in dataclasses.astuple(s))


def test_every_sensor_delivers_at_its_rate():
    w = World(seed=1)
    samples = w.advance(2.0, [0.0] * 4)
    counts = {
        t: sum(isinstance(s, t) for s in samples)
        for t in (ImuSample, MagSample, BaroSample, FlowSample, RangeSample, GpsSample, BatterySample)
    }
    # 5 Hz GPS: the epochs at 0.2 ... 1.8 s have arrived 120 +/- 5 ms later.
    assert counts == {
        ImuSample: 500,
        MagSample: 100,
        BaroSample: 100,
        FlowSample: 100,
        RangeSample: 100,
        GpsSample: 9,
        BatterySample: 20,
    }


def test_samples_arrive_in_time_order_within_the_advanced_window():
    w = World(seed=1)
    t_prev = 0.0
    h = w.airframe.hover_omega_rad_s
    for i in range(1, 400):
        samples = w.advance(i * 0.004, [h * 1.1] * 4)
        times = [s.t_s for s in samples]
        assert times == sorted(times)
        assert all(t_prev < t <= w.t_s + 1e-12 for t in times)
        t_prev = w.t_s


def test_same_seed_gives_identical_samples_and_truth():
    a, b = World(seed=7, scenario=BREEZE), World(seed=7, scenario=BREEZE)
    sa, sb = _flight(a, 2.0), _flight(b, 2.0)
    assert [_key(s) for s in sa] == [_key(s) for s in sb]
    assert np.array_equal(a.truth.pos_ned_m, b.truth.pos_ned_m)


def test_different_seeds_give_different_noise():
    a, b = World(seed=7), World(seed=8)
    ia = [s for s in a.advance(0.1, [0.0] * 4) if isinstance(s, ImuSample)]
    ib = [s for s in b.advance(0.1, [0.0] * 4) if isinstance(s, ImuSample)]
    assert not np.allclose(ia[0].gyro_rad_s, ib[0].gyro_rad_s)


def test_result_does_not_depend_on_how_advance_calls_are_chunked():
    a, b = World(seed=3, scenario=BREEZE), World(seed=3, scenario=BREEZE)
    h = a.airframe.hover_omega_rad_s
    sa = []
    for i in range(1, 3001):
        sa += a.advance(i * 0.004, [h] * 4)
    sb = b.advance(12.0, [h] * 4)  # one call: crosses noise refills and many GPS deliveries
    assert [_key(s) for s in sa] == [_key(s) for s in sb]


def test_changing_one_sensor_leaves_the_others_noise_unchanged():
    a = World(seed=5)
    b = World(WorldConfig(imu=ImuConfig(gyro_noise_density_rad_s_sqrt_hz=1e-3)), seed=5)
    ma = [s.field_body_gauss for s in a.advance(1.0, [0.0] * 4) if isinstance(s, MagSample)]
    mb = [s.field_body_gauss for s in b.advance(1.0, [0.0] * 4) if isinstance(s, MagSample)]
    assert np.array_equal(np.array(ma), np.array(mb))


def test_samples_are_immutable():
    w = World()
    imu = next(s for s in w.advance(0.01, [0.0] * 4) if isinstance(s, ImuSample))
    with pytest.raises(ValueError):
        imu.gyro_rad_s[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        imu.t_s = 3.0  # type: ignore[misc]


def test_imu_at_rest_reads_minus_g_plus_its_bias():
    no_scale = ImuConfig(gyro_scale_std=0.0, gyro_misalignment_std=0.0, accel_scale_std=0.0, accel_misalignment_std=0.0)
    w = World(WorldConfig(imu=no_scale), seed=2)
    imus = [s for s in w.advance(1.0, [0.0] * 4) if isinstance(s, ImuSample)]
    accel = np.mean([s.accel_mps2 for s in imus], axis=0)
    gyro = np.mean([s.gyro_rad_s for s in imus], axis=0)
    truth = w.truth
    assert accel == pytest.approx(np.array([0.0, 0.0, -9.80665]) + truth.accel_bias_mps2, abs=0.03)
    assert gyro == pytest.approx(truth.gyro_bias_rad_s, abs=5e-4)
    assert imus[0].dt_s == pytest.approx(0.004)


def test_accelerometer_sees_the_touchdown_that_stops_a_falling_vehicle():
    """Dropped 2 mm with the rotors off: the IMU's integrated acceleration returns to rest too."""
    no_scale = ImuConfig(gyro_scale_std=0.0, gyro_misalignment_std=0.0, accel_scale_std=0.0, accel_misalignment_std=0.0)
    w = World(WorldConfig(imu=no_scale), seed=2, initial=InitialState(pos_ned_m=(0.0, 0.0, -0.002)))
    imus = [s for s in w.advance(0.2, [0.0] * 4) if isinstance(s, ImuSample)]
    bias = w.truth.accel_bias_mps2
    dv_down = sum((s.accel_mps2[2] - bias[2] + 9.80665) * s.dt_s for s in imus)
    fall_speed = (2.0 * 9.80665 * 0.002) ** 0.5  # 0.2 m/s, what the stop takes away
    assert w.truth.on_ground and np.allclose(w.truth.vel_ned_mps, 0.0)
    assert min(s.accel_mps2[2] for s in imus) < -9.80665 - 0.5 * fall_speed / 0.004  # the spike
    assert abs(dv_down) < 0.2 * fall_speed  # no velocity left over in the integral


def test_truth_reports_battery_drain_and_wind():
    w = World(seed=1, scenario=BREEZE)
    v0 = w.truth.battery_voltage_v
    _flight(w, 3.0)
    truth = w.truth
    assert truth.battery_remaining < 1.0
    assert truth.battery_current_a > 10.0
    assert truth.battery_voltage_v < v0
    assert np.linalg.norm(truth.wind_ned_mps) > 0.5


def test_bad_commands_and_backwards_time_are_errors():
    w = World()
    with pytest.raises(ValueError, match="finite"):
        w.advance(0.1, [np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        w.advance(0.1, [0.0, 0.0, 0.0])
    w.advance(0.2, [0.0] * 4)
    with pytest.raises(ValueError, match="before"):
        w.advance(0.1, [0.0] * 4)


def test_commands_are_clipped_to_the_motor_limits():
    w = World(initial=InitialState(pos_ned_m=(0.0, 0.0, -50.0)))
    w.advance(1.0, [1e6, 1e6, 1e6, 1e6])
    assert w.truth.rotor_rad_s == pytest.approx(np.full(4, w.airframe.omega_max_rad_s), rel=1e-6)
    w.advance(2.0, [-1e6] * 4)
    assert np.all(w.truth.rotor_rad_s >= 0.0)


def test_world_exposes_the_airframe_constants_and_home_field():
    w = World()
    af = w.config.airframe
    assert (af.mass_kg, af.arm_length_m, af.thrust_coeff_n_per_rad2_s2, af.yaw_moment_ratio_m) == (
        1.8,
        0.325,
        2.5e-5,
        0.02,
    )
    assert w.airframe is af
    assert w.magnetic_field.declination_deg == pytest.approx(-5.36, abs=0.05)
    assert w.magnetic_field.inclination_deg == pytest.approx(48.4, abs=0.1)
    assert w.home.lat_deg == 32.06 and w.home.lon_deg == 118.79 and w.home.alt_amsl_m == 20.0
