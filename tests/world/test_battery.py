"""Battery: sag under load and discharge."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.world.battery import BatteryConfig, battery_init_state, battery_params, battery_step


def test_voltage_sags_with_current_and_charge_drains_as_integrated_current():
    cfg = BatteryConfig()
    p = battery_params(cfg, 0.02, 2.5e-5)
    s = battery_init_state(cfg)
    assert s[1] == pytest.approx(16.8)
    battery_step(np.full(4, 420.0), 0.001, s, p)
    hover_a = s[2]
    assert 12.0 < hover_a < 20.0  # 1.8 kg hover on 4S: ~15 A
    assert s[1] == pytest.approx(16.8 - hover_a * cfg.internal_resistance_ohm, abs=0.01)
    for _ in range(60_000):
        battery_step(np.full(4, 420.0), 0.01, s, p)
    assert s[0] == pytest.approx(1.0 - hover_a * 600.0 / (cfg.capacity_mah * 3.6), rel=0.05)


def test_idle_draws_only_the_avionics():
    cfg = BatteryConfig()
    s = battery_init_state(cfg)
    battery_step(np.zeros(4), 0.001, s, battery_params(cfg, 0.02, 2.5e-5))
    assert s[2] == pytest.approx(cfg.avionics_current_a)


def test_a_healthy_pack_never_caps_the_motors_and_an_exhausted_one_does():
    from vehicle_sim.world.battery import RESERVE_SOC, omega_limit_fraction

    cfg = BatteryConfig(initial_remaining=0.15)
    p = battery_params(cfg, 0.02, 2.5e-5)
    s = battery_init_state(cfg)
    battery_step(np.full(4, 600.0), 0.001, s, p)  # full throttle at the low-battery threshold
    assert omega_limit_fraction(s, p) == 1.0
    s[0] = -0.5 * RESERVE_SOC  # half the reserve drawn: the voltage has halved
    battery_step(np.full(4, 420.0), 0.001, s, p)
    assert omega_limit_fraction(s, p) < 420.0 / 600.0  # below hover speed
    for _ in range(100_000):
        battery_step(np.full(4, 420.0), 0.01, s, p)
    assert s[0] == -RESERVE_SOC and omega_limit_fraction(s, p) == 0.0
