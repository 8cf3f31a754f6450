"""Power module: BatterySample rate, ADC noise, and a gauge that tracks the battery model."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.samples import BatterySample, ImuSample
from vehicle_sim.world import battery
from vehicle_sim.world.battery import BatteryConfig
from vehicle_sim.world.config import ConfigError
from vehicle_sim.world.sensors.power import PowerModuleConfig, power_init_state, power_measure, power_params
from vehicle_sim.world.world import InitialState, World, WorldConfig


def _hover_world(**config) -> World:
    hover = World().airframe.hover_omega_rad_s
    initial = InitialState(pos_ned_m=(0.0, 0.0, -5.0), rotor_rad_s=(hover,) * 4)
    return World(WorldConfig(**config), seed=4, initial=initial)


def _fly_and_pair(world: World, t_end_s: float) -> list[tuple[BatterySample, object]]:
    """Advance in 4 ms ticks at hover; pair each battery sample with the truth at its instant."""
    hover = world.airframe.hover_omega_rad_s
    pairs = []
    for i in range(1, int(round(t_end_s / 0.004)) + 1):
        for s in world.advance(i * 0.004, [hover] * 4):
            if isinstance(s, BatterySample):
                assert s.t_s == pytest.approx(world.t_s)  # 10 Hz lands on the 4 ms tick grid
                pairs.append((s, world.truth))
    return pairs


def test_power_module_reports_at_10_hz():
    samples = World(seed=1).advance(3.0, [0.0] * 4)
    times = [s.t_s for s in samples if isinstance(s, BatterySample)]
    assert len(times) == 30
    assert np.diff(times) == pytest.approx(0.1)


def test_readings_track_the_battery_model_within_the_adc_noise():
    pairs = _fly_and_pair(_hover_world(), 6.0)
    cfg = PowerModuleConfig()
    dv = np.array([s.voltage_v - t.battery_voltage_v for s, t in pairs])
    di = np.array([s.current_a - t.battery_current_a for s, t in pairs])
    assert len(pairs) == 60
    assert np.abs(dv).max() < 5 * cfg.voltage_noise_std_v and np.std(dv) > 0.3 * cfg.voltage_noise_std_v
    assert np.abs(di).max() < 5 * cfg.current_noise_std_a and np.std(di) > 0.3 * cfg.current_noise_std_a
    assert min(t.battery_current_a for _, t in pairs) > 10.0  # hover: the readings carry the load
    gauge_error = [abs(s.remaining - t.battery_remaining) for s, t in pairs]
    assert max(gauge_error) < 2e-4


def test_gauge_starts_at_the_pack_charge_and_drains_with_it():
    pack = BatteryConfig(capacity_mah=500.0, initial_remaining=0.5)
    pairs = _fly_and_pair(_hover_world(battery=pack), 20.0)
    first, last = pairs[0], pairs[-1]
    assert first[0].remaining == pytest.approx(0.5, abs=2e-3)
    assert last[0].remaining < first[0].remaining - 0.1  # ~15 A from 500 mAh for 20 s
    assert last[0].remaining == pytest.approx(last[1].battery_remaining, abs=1e-3)


def test_kernel_integrates_the_measured_current_over_each_period():
    pack = BatteryConfig(capacity_mah=1000.0, initial_remaining=0.9)
    p = power_params(PowerModuleConfig(voltage_noise_std_v=0.0, current_noise_std_a=0.0), pack)
    s = power_init_state(pack)
    bat = np.zeros(battery.N_STATE)
    bat[battery.S_VOLTAGE], bat[battery.S_CURRENT] = 15.0, 36.0
    out = np.zeros(3)
    power_measure(bat, s, p, np.zeros(2), out)
    # 36 A for 0.1 s is 3.6 C of 3600 C: a thousandth of the pack.
    assert out == pytest.approx([15.0, 36.0, 0.899])
    bat[battery.S_CURRENT] = 1e9
    power_measure(bat, s, p, np.zeros(2), out)
    assert out[2] == 0.0


def test_power_module_noise_leaves_the_other_sensors_unchanged():
    a = World(seed=5)
    b = World(WorldConfig(power=PowerModuleConfig(voltage_noise_std_v=0.5)), seed=5)
    ia = [s.gyro_rad_s for s in a.advance(1.0, [0.0] * 4) if isinstance(s, ImuSample)]
    ib = [s.gyro_rad_s for s in b.advance(1.0, [0.0] * 4) if isinstance(s, ImuSample)]
    assert np.array_equal(np.array(ia), np.array(ib))


def test_bad_power_module_settings_name_the_key():
    with pytest.raises(ConfigError, match="current_noise_std_a"):
        PowerModuleConfig(current_noise_std_a=-1.0)
    with pytest.raises(ConfigError, match="power.rate_hz"):
        WorldConfig(power=PowerModuleConfig(rate_hz=7.0))
