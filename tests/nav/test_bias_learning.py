"""Accelerometer-bias learning inhibition (nav.bias_learning; issue #14, EKF2's EKF2_ABL_* idea)."""

import dataclasses

import numpy as np

from tests.nav.synth import SynthOptions, make_flight
from vehicle_sim.nav import state as st
from vehicle_sim.nav.bias_learning import AccelBiasLearning
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.samples import ImuSample

_ON = dataclasses.replace(NavConfig(), accel_bias_learn_inhibit=True, accel_bias_learn_takeoff_s=3.0)
_G = np.array([0.0, 0.0, -9.80665])


def _x(down_m=0.0, vel=(0.0, 0.0, 0.0)):
    x = np.zeros(st.N_STATES)
    x[st.QUAT] = (1.0, 0.0, 0.0, 0.0)
    x[st.I_POS + 2] = down_m
    x[st.VEL] = vel
    return x


def test_the_hold_names_its_reason_and_keeps_only_the_right_rows():
    b = AccelBiasLearning(_ON, st.MODE_ERROR15)
    assert b.hold(0.0, _x(), _G, np.zeros(3), True) is None  # on the ground, aided: learn
    h = b.hold(0.1, _x(), 3.0 * _G, np.zeros(3), True)
    assert "|f|" in b.reason and np.all(np.diag(h)[st.E_BA] == 0.0) and np.sum(np.diag(h)) == st.N_ERR15 - 3
    b.hold(0.2, _x(), _G, np.array([0.0, 0.0, 4.0]), True)
    assert "|w|" in b.reason
    h = b.hold(1.0, _x(-2.0, (0.0, 0.0, -1.0)), _G, np.zeros(3), True)  # 0.8 s after the ground
    assert "takeoff" in b.reason and np.all(np.diag(h)[st.E_BA] == 0.0)
    h = b.hold(4.0, _x(-5.0), _G, np.zeros(3), False)  # later, no horizontal aiding: body x, y held
    assert "horizontal" in b.reason and np.diag(h)[st.E_BA].tolist() == [0.0, 0.0, 1.0]
    assert b.hold(4.1, _x(-5.0), _G, np.zeros(3), True) is None
    assert AccelBiasLearning(NavConfig(), st.MODE_ERROR15).hold(0.0, _x(), 3.0 * _G, np.zeros(3), True) is None


def test_the_accel_bias_stays_put_during_takeoff_and_is_learned_again_after():
    flight = make_flight(SynthOptions(duration_s=16.0, seed=2, flow=False))
    est = Estimator(config=_ON)
    rows = []
    for s in flight.samples:
        est.handle(s)
        if isinstance(s, ImuSample) and est.aligned:
            rows.append((s.t_s, *est.filt.x[st.BA], est.bias_learning.reason))
    t = np.array([r[0] for r in rows])
    ba = np.array([r[1:4] for r in rows], dtype=float)
    held = np.array(["takeoff" in r[4] for r in rows])
    assert held.any(), "the flight never took off"
    first = np.argmax(held)
    run = held[first:]
    last = first + (np.argmin(run) if not run.all() else run.size) - 1
    assert t[last] - t[first] > 2.0  # about accel_bias_learn_takeoff_s
    # no update moved it meanwhile (from 0.5 s in: a GPS replay over the hold's first
    # 0.2 s re-runs the updates before it from an older snapshot under the hold)
    settled = np.searchsorted(t, t[first] + 0.5)
    assert np.allclose(ba[settled], ba[last], rtol=0, atol=1e-12)
    assert np.max(np.abs(ba[-1] - ba[last])) > 1e-4  # learned again afterwards
