"""World profiles: the plumbing, and each realistic effect against truth."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from vehicle_sim.samples import ImuSample
from vehicle_sim.scenario import Scenario, load_scenario
from vehicle_sim.world import engine
from vehicle_sim.world.config import ConfigError
from vehicle_sim.world.sensors import imu, mag
from vehicle_sim.world.sensors.imu import ImuConfig
from vehicle_sim.world.world import InitialState, World, WorldConfig

REALISTIC = Scenario().with_profile("realistic")
G = 9.80665


def _hover_imu(world: World, seconds: float, omega: float | None = None) -> np.ndarray:
    """(N, 6) accel and gyro of a world held in the air at a constant rotor speed."""
    w = world.airframe.hover_omega_rad_s if omega is None else omega
    rows = []
    for k in range(1, int(round(seconds / 0.004)) + 1):
        for s in world.advance(k * 0.004, [w] * 4):
            if isinstance(s, ImuSample):
                rows.append(np.r_[s.accel_mps2, s.gyro_rad_s])
    return np.array(rows)


def _aloft(config: WorldConfig | None = None, scenario: Scenario = REALISTIC) -> World:
    h = WorldConfig().airframe.hover_omega_rad_s
    return World(config, seed=3, scenario=scenario, initial=InitialState(pos_ned_m=(0, 0, -50.0), rotor_rad_s=(h,) * 4))


def test_the_default_profile_is_paper_and_realistic_differs_only_where_the_file_says():
    assert Scenario().world.profile == "paper"
    assert WorldConfig.for_profile("paper") == WorldConfig()
    real = WorldConfig.for_profile("realistic")
    assert real.imu.vibration_accel_mps2 > 0.0 and real.imu.accel_range_mps2 == pytest.approx(16 * G, rel=1e-3)
    assert real.airframe == WorldConfig().airframe and real.range_finder == WorldConfig().range_finder
    assert World(scenario=REALISTIC).config == real


def test_an_unknown_profile_is_a_clear_error(tmp_path: Path):
    with pytest.raises(ConfigError, match="unknown world profile 'windy'.*paper, realistic"):
        Scenario().with_profile("windy")
    f = tmp_path / "s.toml"
    f.write_text('[world]\nprofile = "windy"\n')
    with pytest.raises(ConfigError, match="world.profile.*paper, realistic"):
        load_scenario(f)
    f.write_text('[world]\nprofile = "realistic"\n')
    assert load_scenario(f).world.profile == "realistic"


def test_paper_draws_no_extra_noise_and_realistic_does_only_where_asked():
    """The paper world's noise cursors move exactly as before (no branch draws on it)."""
    paper, real = _aloft(scenario=Scenario()), _aloft()
    _hover_imu(paper, 0.2)
    _hover_imu(real, 0.2)
    cur_p = paper._cursors.copy()
    cur_r = real._cursors.copy()
    assert cur_p[engine.STREAM_IMU] == cur_r[engine.STREAM_IMU]  # vibration is deterministic in the rotor angle
    mags = 0.2 * 50
    assert cur_r[engine.STREAM_MAG] - cur_p[engine.STREAM_MAG] == mags * mag.N_RESIDUAL_NOISE


def test_vibration_shows_the_aliased_blade_pass_line():
    """Blade pass 2 Omega / 2 pi ~ 134 Hz sampled at 1 kHz, averaged to 250 Hz: a line at 250 - 134 Hz."""
    world = _aloft()
    omega = world.airframe.hover_omega_rad_s
    a = _hover_imu(world, 2.0)[:, 2]
    a = a - a.mean()
    f = np.fft.rfftfreq(len(a), 1.0 / 250.0)
    p = np.abs(np.fft.rfft(a * np.hanning(len(a)))) ** 2
    blade_hz = 2.0 * omega / (2.0 * math.pi)
    alias_hz = 250.0 - blade_hz
    peak = f[np.argmax(p)]
    assert peak == pytest.approx(alias_hz, abs=1.5)
    near = (np.abs(f - alias_hz) < 3.0)
    assert p[near].sum() / p.sum() > 0.3
    paper = _hover_imu(_aloft(scenario=Scenario()), 2.0)
    assert a.std() > 10.0 * paper[:, 2].std()


def _raw_shake(omega: float, steps: int = 4000) -> np.ndarray:
    """The vibration alone at the physics rate (zero truth, no DLPF), accel z, through `imu.imu_vibrate`."""
    cfg = WorldConfig.for_profile("realistic").imu
    p = imu.imu_params(dataclasses.replace(cfg, gyro_dlpf_hz=0.0, accel_dlpf_hz=0.0))
    angle = np.zeros(imu.N_VIB_STATE)
    out = np.empty(steps)
    for k in range(steps):
        gs, acc = np.zeros(3), np.zeros(3)
        imu.imu_vibrate(np.full(4, omega) * (1.0 + 0.01 * np.arange(4)), 0.001, angle, p, np.zeros(3), np.zeros(3),
                        gs, acc)  # fmt: skip
        out[k] = acc[2]
    return out


def test_vibration_grows_with_rotor_speed_squared():
    """At the physics rate (before the averaging, whose gain depends on frequency) the shake scales as Omega^2."""
    ratio = _raw_shake(420.0).std() / _raw_shake(0.8 * 420.0).std()
    assert ratio == pytest.approx(1.0 / 0.8**2, rel=0.05)


def test_accelerometer_clips_at_16_g_before_the_average():
    """A violent shake: the raw sensor saturates at +-16 g, so no average can exceed it, and the mean shifts."""
    cfg = WorldConfig.for_profile("realistic")
    # The fundamental alone and no DLPF: the harmonic and the smoothing keep the 250 Hz averages inside the rails.
    raw = dataclasses.replace(cfg.imu, vibration_accel_mps2=120.0, gyro_dlpf_hz=0.0, accel_dlpf_hz=0.0,
                              vibration_harmonic_ratio=0.0)  # fmt: skip
    shaky = dataclasses.replace(cfg, imu=raw)
    a = _hover_imu(_aloft(shaky), 1.0)
    assert np.abs(a[:, :3]).max() <= 16 * G + 1e-9
    assert np.abs(a[:, 2]).max() > 12 * G  # it does reach the rails


def test_imu_vibrate_kernel_clips_each_physics_sample():
    p = imu.imu_params(ImuConfig(vibration_accel_mps2=500.0, vibration_gyro_rad_s=100.0, accel_range_mps2=16 * G,
                                 gyro_dlpf_hz=188.0, accel_dlpf_hz=184.0))  # the DLPF's overshoot clips too
    angle = np.zeros(imu.N_VIB_STATE)
    gs, as_ = np.zeros(3), np.zeros(3)
    for _ in range(50):
        g1, a1 = gs.copy(), as_.copy()
        imu.imu_vibrate(np.full(4, 420.0), 0.001, angle, p, np.zeros(3), np.array([0, 0, -G]), gs, as_)
        assert np.all(np.abs(as_ - a1) <= 16 * G + 1e-9)
        assert np.all(np.abs(gs - g1) <= p[imu.P_RANGE_G] + 1e-9)


def test_mag_motor_interference_is_proportional_to_current():
    cfg = WorldConfig.for_profile("realistic").mag
    p = mag.mag_params(cfg)
    s = mag.mag_init_state(cfg, np.random.default_rng(0))
    s[mag.S_RESIDUAL] = 0.0
    field = np.array([0.2, 0.0, 0.4])
    out0, out10, out30 = np.empty(3), np.empty(3), np.empty(3)
    xi = np.zeros(mag.N_NOISE)
    for current, out in ((0.0, out0), (10.0, out10), (30.0, out30)):
        mag.mag_measure(field, current, np.zeros(3), s, p, xi, out)
    d10, d30 = out10 - out0, out30 - out0
    np.testing.assert_allclose(d30, 3.0 * d10, rtol=1e-12)
    assert np.linalg.norm(d10) == pytest.approx(10.0 * cfg.current_coeff_gauss_per_a, rel=1e-9)


def test_mag_residual_has_its_sigma_and_correlation_time_and_truth_carries_it():
    cfg = WorldConfig.for_profile("realistic").mag
    p = mag.mag_params(cfg)
    s = np.zeros(mag.N_STATE)
    rng = np.random.default_rng(1)
    n = 20000
    series = np.empty(n)
    for k in range(n):
        d = np.zeros(3)
        mag.mag_residual_step(s, p, rng.standard_normal(3), d)
        series[k] = d[0]
    assert series[200:].std() == pytest.approx(cfg.residual_std_gauss, rel=0.15)
    lag = int(round(cfg.residual_tau_s * cfg.rate_hz))
    x = series[200:]
    rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.08)
    # The world's truth carries it in the magnetometer bias.
    world = _aloft()
    _hover_imu(world, 0.5)
    st, m0 = world._st, engine.MAG0
    current = st[engine.BAT0 + 3]  # battery.S_MOTOR_CURRENT
    residual = st[m0 + 12 : m0 + 15]
    expected = st[m0 + 9 : m0 + 12] + residual + cfg.current_coeff_gauss_per_a * current * p[mag.P_DIR]
    assert np.linalg.norm(residual) > 0.0
    np.testing.assert_allclose(world.truth.mag_bias_body_gauss, expected, rtol=1e-12)


def test_the_realistic_receiver_reports_a_moving_sky_and_drops_to_2d_fixes():
    from vehicle_sim.samples import GpsSample

    cfg = WorldConfig.for_profile("realistic").gps
    world = World(scenario=REALISTIC, seed=4)
    fixes = [s for s in world.advance(900.0, np.zeros(4)) if isinstance(s, GpsSample)]
    used = np.array([s.satellites for s in fixes])
    eph = np.array([s.eph_m for s in fixes])
    assert used.min() >= cfg.satellites - cfg.sky_satellites_spread and used.max() <= cfg.satellites + 3
    assert len(set(used.tolist())) >= 3
    np.testing.assert_allclose(eph, cfg.eph_m * np.sqrt(cfg.satellites / used))  # fewer satellites, worse eph
    # Drops: at 120 an hour (to see some in a short test), each fix_drop_s long.
    import dataclasses

    base = WorldConfig.for_profile("realistic")
    often = dataclasses.replace(base, gps=dataclasses.replace(base.gps, fix_drops_per_hour=120.0))
    fixes = [s for s in World(often, seed=4, scenario=REALISTIC).advance(900.0, np.zeros(4)) if isinstance(s, GpsSample)]
    drops = np.array([s.fix_type == 2 for s in fixes])
    fraction = 120.0 / 3600.0 * cfg.fix_drop_s  # drops overlapping make it a little less
    assert drops.mean() == pytest.approx(fraction, rel=0.5)
    starts = np.flatnonzero(np.diff(drops.astype(int)) == 1)
    assert len(starts) >= 10
    paper = [s for s in World(seed=4).advance(60.0, np.zeros(4)) if isinstance(s, GpsSample)]
    assert {(s.fix_type, s.satellites, s.eph_m) for s in paper} == {(3, 14, 1.0)}


def test_multipath_adds_noise_near_the_ground_only():
    import dataclasses

    base = WorldConfig.for_profile("realistic")
    loud = dataclasses.replace(base, gps=dataclasses.replace(base.gps, multipath_noise_m=3.0, pos_bias_std_horizontal_m=0.0))
    from vehicle_sim.samples import GpsSample

    def spread(world: World) -> float:
        fixes = [s for s in world.advance(60.0, np.zeros(4)) if isinstance(s, GpsSample)]
        lat = np.array([s.lat_deg for s in fixes]) * 111_320.0
        return float(np.diff(lat).std())

    ground = spread(World(loud, seed=5, scenario=REALISTIC))
    quiet = spread(World(dataclasses.replace(loud, gps=dataclasses.replace(loud.gps, multipath_noise_m=0.0)), seed=5,
                         scenario=REALISTIC))  # fmt: skip
    assert ground > 10.0 * quiet and ground == pytest.approx(3.0 * (1 - 0.15 / 2.0) * math.sqrt(2), rel=0.2)


@pytest.mark.parametrize("command", ["run", "fly"])
def test_run_and_fly_refuse_an_unknown_profile_with_exit_2(command, capsys):
    from vehicle_sim.cli import main

    assert main([command, "--world-profile", "gritty"]) == 2
    captured = capsys.readouterr()
    assert "unknown --world-profile 'gritty' (known: paper, realistic)" in captured.out + captured.err


def test_the_vibration_message_reflects_the_realistic_shake():
    """The autopilot's VIBRATION metric (accel variance, `flight_vehicle.py`) sees the vibration."""
    from vehicle_sim.evaluation.scenarios import resolve
    from vehicle_sim.flight_vehicle import FlightVehicle
    from vehicle_sim.simulate import Action, ScheduledCommand, Simulation, _send

    levels = {}
    for profile in ("paper", "realistic"):
        sc = resolve("hover").with_profile(profile)
        sim = Simulation(mission=sc.mission, scenario=sc.world, params=sc.params, seed=0, home=sc.home)
        vehicle = FlightVehicle(sim)
        started = False
        while sim.t_s < 25.0:
            if not started and round(sim.t_s / 0.004) % 125 == 0:
                started = _send(sim.autopilot, ScheduledCommand(0.0, Action.START_MISSION)).accepted
            vehicle.step()
        assert sim.autopilot.in_air
        levels[profile] = np.array(vehicle.snapshot().vibration_mps2)
    assert np.all(levels["paper"] < 0.3)
    assert np.all(levels["realistic"] > 10.0 * levels["paper"])
