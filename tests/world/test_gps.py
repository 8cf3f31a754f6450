"""GPS: PPS timestamps, latency and jitter, error statistics and faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.world.allan import overlapping_adev
from vehicle_sim.geodesy import geodetic_to_ned
from vehicle_sim.samples import GpsSample
from vehicle_sim.scenario import Faults, GpsJump, GpsLoss, Scenario
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.sensors.gps import GpsConfig, gps_init_state, gps_measure, gps_params
from vehicle_sim.world.world import InitialState, World, WorldConfig

PERFECT = GpsConfig(
    pos_bias_std_horizontal_m=0.0,
    pos_bias_std_vertical_m=0.0,
    pos_noise_std_horizontal_m=0.0,
    pos_noise_std_vertical_m=0.0,
    vel_noise_std_horizontal_mps=0.0,
    vel_noise_std_vertical_mps=0.0,
)


def _moving_world(gps: GpsConfig, scenario: Scenario | None = None) -> World:
    af = Airframe(rotor_drag_per_s=0.0, drag_area_m2=0.0)
    h = af.hover_omega_rad_s
    cfg = WorldConfig(airframe=af, gps=gps)
    return World(
        cfg,
        seed=3,
        scenario=scenario,
        initial=InitialState(pos_ned_m=(0.0, 0.0, -10.0), vel_ned_mps=(3.0, -2.0, 0.0), rotor_rad_s=(h,) * 4),
    )


def _fly(world: World, t_end: float) -> tuple[list[GpsSample], dict[int, np.ndarray]]:
    h = world.airframe.hover_omega_rad_s
    truth_at: dict[int, np.ndarray] = {}
    fixes: list[GpsSample] = []
    for i in range(1, int(round(t_end / 0.004)) + 1):
        fixes += [s for s in world.advance(i * 0.004, [h] * 4) if isinstance(s, GpsSample)]
        truth_at[i * 4] = world.truth.pos_ned_m
    return fixes, truth_at


def test_pps_timestamp_is_the_truth_time_the_fix_measured():
    w = _moving_world(PERFECT)
    fixes, truth_at = _fly(w, 3.0)
    assert len(fixes) >= 14
    for g in fixes:
        measured = geodetic_to_ned(g.lat_deg, g.lon_deg, g.alt_amsl_m, w.home)
        assert measured == pytest.approx(truth_at[int(round(g.t_pps_s * 1000))], abs=1e-6)
        assert g.vel_ned_mps == pytest.approx([3.0, -2.0, 0.0], abs=1e-9)


def test_delivery_lags_by_the_configured_latency_within_the_jitter():
    cfg = PERFECT
    w = _moving_world(cfg)
    fixes, _ = _fly(w, 10.0)
    lags = np.array([g.t_s - g.t_pps_s for g in fixes])
    assert np.all(np.abs(lags - cfg.latency_s) <= cfg.latency_jitter_s + 1e-12)
    assert lags.std() > 0.3 * cfg.latency_jitter_s / math.sqrt(3.0)  # the jitter is really there
    assert all(a.t_s < b.t_s for a, b in zip(fixes, fixes[1:]))
    assert all(abs(b.t_pps_s - a.t_pps_s - 1.0 / cfg.rate_hz) < 1e-9 for a, b in zip(fixes, fixes[1:]))


def test_fixes_are_returned_by_the_advance_call_that_covers_their_arrival():
    w = _moving_world(PERFECT)
    h = w.airframe.hover_omega_rad_s
    for i in range(1, 500):
        t0 = w.t_s
        for s in w.advance(i * 0.004, [h] * 4):
            assert t0 < s.t_s <= w.t_s + 1e-12


def test_white_position_noise_allan_deviation_matches_sigma():
    cfg = GpsConfig(pos_bias_std_horizontal_m=0.0, pos_bias_std_vertical_m=0.0)
    s = gps_init_state(cfg, np.random.default_rng(1))
    p = gps_params(cfg)
    n = int(20 * 60 * cfg.rate_hz)
    xi = np.random.default_rng(2).standard_normal((n, 9))
    pos, vel = np.empty((n, 3)), np.empty((n, 3))
    zero = np.zeros(3)
    for k in range(n):
        gps_measure(zero, zero, s, p, xi[k], pos[k], vel[k])
    adev = overlapping_adev(pos, cfg.rate_hz, np.array([1.0]))[0]
    sig = np.array([cfg.pos_noise_std_horizontal_m] * 2 + [cfg.pos_noise_std_vertical_m])
    assert adev == pytest.approx(sig / math.sqrt(cfg.rate_hz), rel=0.10)
    assert vel.std(axis=0) == pytest.approx([0.1, 0.1, 0.2], rel=0.05)


def test_gauss_markov_bias_has_configured_sigma():
    cfg = GpsConfig(pos_noise_std_horizontal_m=0.0, pos_noise_std_vertical_m=0.0, pos_bias_tau_s=1.0)
    p = gps_params(cfg)
    finals = []
    rng = np.random.default_rng(4)
    for _ in range(2000):
        s = gps_init_state(cfg, rng)
        pos, vel = np.empty(3), np.empty(3)
        for _ in range(20):
            gps_measure(np.zeros(3), np.zeros(3), s, p, rng.standard_normal(9), pos, vel)
        finals.append(pos.copy())
    assert np.std(finals, axis=0) == pytest.approx([1.0, 1.0, 2.0], rel=0.08)


def test_gps_loss_reports_no_fix_and_a_jump_offsets_the_position():
    scenario = Scenario(
        faults=Faults(
            gps_loss=(GpsLoss(t_start_s=1.0, t_end_s=2.0),),
            gps_jump=(GpsJump(t_s=3.0, duration_s=1.0, offset_m=10.0, bearing_deg=90.0),),
        )
    )
    w = _moving_world(PERFECT, scenario)
    fixes, truth_at = _fly(w, 5.0)
    for g in fixes:
        if 1.0 <= g.t_pps_s < 2.0:
            assert g.fix_type == 0 and g.eph_m > 50.0
            continue
        assert g.fix_type == 3
        offset = geodetic_to_ned(g.lat_deg, g.lon_deg, g.alt_amsl_m, w.home) - truth_at[int(round(g.t_pps_s * 1000))]
        jumped = 3.0 <= g.t_pps_s < 4.0
        assert offset == pytest.approx([0.0, 10.0 if jumped else 0.0, 0.0], abs=1e-5)


def test_degraded_fix_reports_its_accuracy_and_is_noisier():
    from vehicle_sim.scenario import GpsDegraded

    bad = GpsDegraded(t_start_s=2.0, t_end_s=6.0, extra_noise_horizontal_m=3.0, eph_m=5.0, satellites=6)
    w = _moving_world(PERFECT, Scenario(faults=Faults(gps_degraded=(bad,))))
    fixes, truth_at = _fly(w, 6.0)
    errors = []
    for g in fixes:
        err = geodetic_to_ned(g.lat_deg, g.lon_deg, g.alt_amsl_m, w.home) - truth_at[int(round(g.t_pps_s * 1000))]
        if 2.0 <= g.t_pps_s < 6.0:
            assert (g.eph_m, g.satellites, g.fix_type) == (5.0, 6, 3)
            errors.append(err[:2])
        else:
            assert g.eph_m == PERFECT.eph_m and np.abs(err).max() < 1e-5
    assert np.std(errors) == pytest.approx(3.0, rel=0.3)
