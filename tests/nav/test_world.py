"""The filters on the real world flying a scripted square (truth-driven flyer, 3 m/s wind).

One flight per scenario is recorded per session and replayed through every filter.
"""

import numpy as np
import pytest

from tests.nav.metrics import errors, rms
from vehicle_sim.nav import health
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.runner import run
from vehicle_sim.scenario import BaroSpike, Faults, GpsJump, MagDisturbance, Scenario, WindConfig
from vehicle_sim.world.scripted import FlightPlan, fly_scripted
from vehicle_sim.world.world import World

pytestmark = pytest.mark.xdist_group("nav_world")
WIND = WindConfig(mean_speed_mps=3.0, turbulence="gauss_markov")


class Recording:
    """Samples and truth of one scripted flight."""

    def __init__(self, scenario, plan, t_end_s, seed):
        world = World(seed=seed, scenario=scenario)
        r = fly_scripted(world, plan, t_end_s)
        self.home = world.home
        self.samples = r.samples
        self.t_s = np.array([x.t_s for x in r.truth])
        self.pos = np.array([x.pos_ned_m for x in r.truth])
        self.vel = np.array([x.vel_ned_mps for x in r.truth])
        self.q = np.array([x.q_wxyz for x in r.truth])
        self.accel_bias = np.array([x.accel_bias_mps2 for x in r.truth])
        self.gyro_bias = np.array([x.gyro_bias_rad_s for x in r.truth])
        self.airborne = np.array([not x.on_ground for x in r.truth])
        self.gps_bias = np.array([x.gps_bias_ned_m for x in r.truth])

    def err(self, hist):
        return errors(hist, self.t_s, self.pos, self.vel, self.q, self.home)

    def gps_horizontal_rmse(self):
        from vehicle_sim import geodesy

        out = []
        for s in self.samples:
            if type(s).__name__ == "GpsSample" and s.fix_type >= 3:
                p = geodesy.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.home)
                k = min(np.searchsorted(self.t_s, s.t_pps_s - 1e-9), len(self.t_s) - 1)
                out.append(np.linalg.norm(p[:2] - self.pos[k, :2]))
        return float(np.sqrt(np.mean(np.square(out))))


@pytest.fixture(scope="session")
def square_flight():
    return Recording(Scenario(wind=WIND), FlightPlan.square(side_m=20.0, alt_m=5.0, hold_s=2.0), 80.0, seed=1)


@pytest.fixture(scope="session")
def square_runs(square_flight):
    return {
        key: run(square_flight.samples, key[0], naive_gps=key[1], every_n_imu=5)
        for key in [("srcdkf", False), ("ekf", False), ("srcdkf", True)]
    }


@pytest.mark.parametrize("kind", ["srcdkf", "ekf", "srcdkf-additive16"])
def test_world_square_flight_accuracy_meets_targets(square_flight, square_runs, kind):
    if kind == "srcdkf-additive16":
        h = run(square_flight.samples, "srcdkf", "additive16", every_n_imu=5)
    else:
        h = square_runs[(kind, False)]
    e = square_flight.err(h)
    m = h.t_s > 5.0
    assert np.degrees(rms(e["tilt"], m)).max() < 1.0
    assert np.degrees(rms(e["yaw"], m)) < 3.0
    horiz = rms(np.linalg.norm(e["pos"][:, :2], axis=1), m)
    assert horiz < 2.0
    assert horiz <= square_flight.gps_horizontal_rmse()
    assert rms(np.linalg.norm(e["vel"], axis=1), m) < 0.3
    assert h.resets == 0 and h.refused == 0


def test_world_delayed_gps_beats_naive_during_manoeuvres(square_flight, square_runs):
    """Compared on the error the filter can act on: position minus the GPS's own slow bias."""
    d, n = square_runs[("srcdkf", False)], square_runs[("srcdkf", True)]
    ed, en = square_flight.err(d), square_flight.err(n)
    speed = np.linalg.norm(square_flight.vel[ed["idx"], :2], axis=1)
    moving = (d.t_s > 5.0) & (speed > 1.0)
    bias = square_flight.gps_bias[ed["idx"], :2]
    pd = rms(np.linalg.norm(ed["pos"][:, :2] - bias, axis=1), moving)
    pn = rms(np.linalg.norm(en["pos"][:, :2] - bias, axis=1), moving)
    assert pd < 0.9 * pn
    assert rms(np.linalg.norm(ed["vel"][:, :2], axis=1), moving) < rms(np.linalg.norm(en["vel"][:, :2], axis=1), moving)


def test_world_full_nees_inside_single_run_band_at_most_epochs(square_flight, square_runs):
    """Full 15-state NEES (p, v, dtheta, b_a, b_g against truth) in the chi2(15) 95 % band.

    From 10 s: alignment ends at ~1 s and the yaw and gyro-bias transients of the
    first seconds (not covered by the datum terms) are over by then (README, NEES).
    """
    h = square_runs[("srcdkf", False)]
    e = square_flight.err(h)
    i = e["idx"]
    x = np.hstack([-e["pos"], -e["vel"], e["att"], -(h.accel_bias_mps2 - square_flight.accel_bias[i]),
                   -(h.gyro_bias_rad_s - square_flight.gyro_bias[i])])
    nees = np.einsum("ni,ni->n", x, np.linalg.solve(h.cov, x[..., None])[..., 0])
    m = h.t_s > 10.0
    inside = (nees[m] > 6.262) & (nees[m] < 27.488)  # chi2(15) 2.5 % / 97.5 %
    assert inside.mean() >= 0.9


def test_world_gps_consider_update_keeps_position_but_costs_tilt(square_flight, square_runs):
    """gps_updates_attitude=False: GPS no longer levels the attitude, so tilt is worse (README)."""
    h = run(square_flight.samples, config=NavConfig(gps_updates_attitude=False), every_n_imu=5)
    e, e_default = square_flight.err(h), square_flight.err(square_runs[("srcdkf", False)])
    m = h.t_s > 5.0
    assert rms(np.linalg.norm(e["pos"][:, :2], axis=1), m) < 2.0
    assert np.degrees(rms(e["tilt"], m)).max() < 3.0
    assert rms(e_default["tilt"], m).max() < rms(e["tilt"], m).max()
    assert h.resets == 0


@pytest.fixture(scope="session")
def fault_flight():
    faults = Faults(
        gps_jump=(GpsJump(t_s=20.0, duration_s=5.0, offset_m=50.0, bearing_deg=90.0),),
        baro_spike=(BaroSpike(t_s=32.0, duration_s=1.0, magnitude_m=10.0),),
        mag_disturbance=(MagDisturbance(t_start_s=38.0, t_end_s=50.0, axis="x", magnitude_gauss=0.15),),
    )
    rec = Recording(Scenario(wind=WIND, faults=faults), FlightPlan.hover(alt_m=5.0, hold_s=50.0), 56.0, seed=2)
    return rec, run(rec.samples, every_n_imu=5)


def test_world_fifty_metre_gps_jump_is_rejected_and_flagged(fault_flight):
    rec, h = fault_flight
    during = (h.t_s > 20.5) & (h.t_s < 25.0)
    assert np.mean(h.flags[during] & health.FLAG_GPS_GLITCH > 0) > 0.95
    e = rec.err(h)
    assert np.linalg.norm(e["pos"][during, :2], axis=1).max() < 3.0


def test_world_baro_spike_is_rejected(fault_flight):
    rec, h = fault_flight
    e = rec.err(h)
    before = np.abs(e["pos"][(h.t_s > 29.0) & (h.t_s < 31.5), 2]).max()
    near = (h.t_s > 31.5) & (h.t_s < 34.0)
    assert np.abs(e["pos"][near, 2]).max() < before + 0.3


def test_world_mag_disturbance_does_not_pull_roll_pitch(fault_flight):
    rec, h = fault_flight
    e = rec.err(h)
    before = np.degrees(np.abs(e["tilt"][(h.t_s > 33.0) & (h.t_s < 38.0)])).max(axis=0)
    during = np.degrees(np.abs(e["tilt"][(h.t_s > 38.0) & (h.t_s < 52.0)])).max(axis=0)
    assert np.all(during - before < 1.0)


def test_world_faults_never_produce_nan(fault_flight):
    _, h = fault_flight
    assert all(np.all(np.isfinite(a)) for a in (h.pos_ned_m, h.vel_ned_mps, h.q_wxyz, h.cov, h.ratios))


def test_world_sixty_second_gps_outage_at_five_metres_drifts_little_with_flow_and_baro():
    from vehicle_sim.scenario import GpsLoss

    rec = Recording(Scenario(wind=WIND, faults=Faults(gps_loss=(GpsLoss(t_start_s=12.0, t_end_s=72.0),))),
                    FlightPlan.hover(alt_m=5.0, hold_s=70.0), 74.0, seed=3)
    h = run(rec.samples, every_n_imu=5)
    e = rec.err(h)
    out = (h.t_s >= 12.0) & (h.t_s < 72.0)
    k0 = int(np.argmax(out))
    horiz = np.linalg.norm(e["pos"][:, :2], axis=1)
    # drift = largest horizontal error during the outage minus its value when it began
    assert horiz[out].max() - horiz[k0] < 3.0
    # height: the change of the vertical error over the outage (the origin's GPS
    # height error at the first fix is common to both and not the filter's doing)
    assert np.abs(e["pos"][out, 2] - e["pos"][k0, 2]).max() < 0.5
    assert np.all(h.flags[out] & health.FLAG_POS_HORIZ_REL)
    assert not np.any(h.flags[out & (h.t_s > 18.0)] & health.FLAG_POS_HORIZ_ABS)
