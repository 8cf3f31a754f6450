"""`--replay FILE.tlog`: the pipeline on a synthetic flight's telemetry, clean and faulty.

Truth is the synthetic flight's (tests/nav/synth.py); the faults are those of a
real companion link: loss, reordering and duplicates, an autopilot reboot, a GPS
that stops, a 50 Hz IMU stream, one that stalls.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.companion.synth_tlog import LinkFaults, make_tlog
from vehicle_sim.companion.csvlog import CsvLog
from vehicle_sim.companion.offline import run_tlog
from vehicle_sim.companion.pipeline import Pipeline
from vehicle_sim.replay.report import csv_header

DURATION_S = 25.0


def _run(tmp_path, name: str, faults: LinkFaults | None = None, flight=None):
    tlog = tmp_path / f"{name}.tlog"
    fl = make_tlog(tlog, faults, DURATION_S)
    csv = tmp_path / f"{name}.csv"
    log = CsvLog(csv)
    p = Pipeline(profile="sim", on_imu=log.row)
    run_tlog(tlog, p)
    log.close()
    return p, fl, csv


def _errors(fl, csv):
    d = np.genfromtxt(csv, delimiter=",", names=True)
    k = np.clip(np.round(d["t_s"] / 0.004).astype(int), 0, len(fl.t_s) - 1)
    pos = np.column_stack([d["n_m"], d["e_m"], d["d_m"]])
    return d, pos - fl.pos_ned_m[k]


def test_the_replay_is_bit_identical_and_follows_truth(tmp_path):
    p, fl, csv = _run(tmp_path, "a")
    _, _, csv2 = _run(tmp_path, "b")
    assert csv.read_bytes() == csv2.read_bytes()
    d, err = _errors(fl, csv)
    assert csv.read_text().splitlines()[0].startswith(csv_header() + ",ap_q_w,")
    late = d["t_s"] > 10.0
    assert np.all(np.isfinite(err[late]))
    assert np.max(np.hypot(err[late, 0], err[late, 1])) < 0.6
    # the autopilot's columns are its LOCAL_POSITION_NED (here: truth), about the same origin
    assert np.nanmax(np.abs(d["n_m"][late] - d["ap_n_m"][late])) < 0.8
    assert p.restarts == 0 and not p.dropped


def test_loss_reordering_and_duplicates_never_propagate_twice(tmp_path):
    p, fl, csv = _run(tmp_path, "lossy", LinkFaults(loss=0.2, reorder=0.2, duplicate=0.05))
    d, err = _errors(fl, csv)
    assert p.dropped["HIGHRES_IMU"] > 100  # the duplicates and the swapped-behind messages
    assert np.all(np.diff(d["t_s"]) > 0)  # every row a new IMU time: no double propagation
    late = d["t_s"] > 10.0
    assert np.all(np.isfinite(err[late]))
    assert np.max(np.hypot(err[late, 0], err[late, 1])) < 1.5
    assert p.restarts == 0


def test_an_autopilot_reboot_restarts_the_filter_cleanly(tmp_path):
    # on the ground (the synthetic flight takes off at 6 s): the new filter aligns statically again
    p, fl, csv = _run(tmp_path, "reboot", LinkFaults(reboot_at_s=3.5))
    assert p.restarts == 1
    assert any("reboot" in e.text for e in p.events)
    d = np.genfromtxt(csv, delimiter=",", names=True)
    new_epoch = np.argmax(np.diff(d["t_s"]) < 0) + 1
    assert new_epoch > 0 and d["t_s"][new_epoch] < 0.1
    after = d[new_epoch:]
    aligned = np.isfinite(after["q_w"])
    assert aligned.any() and aligned[np.argmax(aligned):].all()  # aligned again, and stays so
    assert np.isfinite(after["n_m"][after["t_s"] > 12.0]).all()
    truth_t = after["t_s"] + 3.5
    k = np.clip(np.round(truth_t / 0.004).astype(int), 0, len(fl.t_s) - 1)
    late = after["t_s"] > 12.0
    err = np.hypot(after["n_m"] - fl.pos_ned_m[k, 0], after["e_m"] - fl.pos_ned_m[k, 1])[late]
    assert np.max(err) < 1.0


def test_gps_stopping_on_a_50_hz_imu_is_said_and_stays_finite(tmp_path):
    p, fl, csv = _run(tmp_path, "gps_stop", LinkFaults(imu_every=5, gps_stop_at_s=15.0))
    assert any(e.text.startswith("gps: no fix") for e in p.events)
    d, err = _errors(fl, csv)
    assert 0.9 * DURATION_S * 50 < len(d) <= DURATION_S * 50
    before = (d["t_s"] > 10.0) & (d["t_s"] < 15.0)
    assert np.max(np.hypot(err[before, 0], err[before, 1])) < 1.0
    assert np.all(np.isfinite(d["q_w"][d["t_s"] > 10.0]))
    assert p.est.solution().pos_ned_m is not None and np.all(np.isfinite(p.est.solution().q_wxyz))


def test_a_50_hz_imu_stalling_for_0_3_s_every_2_s_is_integrated_through_the_holes(tmp_path):
    # the loaded vehicle of the loop flight: skipping the holes lost 0.3 s of turn and travel each time
    p, fl, csv = _run(tmp_path, "stall", LinkFaults(imu_every=5, imu_stall=(2.0, 0.3)))
    d, err = _errors(fl, csv)
    late = d["t_s"] > 10.0
    assert np.max(np.hypot(err[late, 0], err[late, 1])) < 1.0
    k = np.clip(np.round(d["t_s"][late] / 0.004).astype(int), 0, len(fl.t_s) - 1)
    q = np.column_stack([d[c][late] for c in ("q_w", "q_x", "q_y", "q_z")])
    angle_deg = np.degrees(2 * np.arccos(np.minimum(np.abs(np.sum(q * fl.q_wxyz[k], axis=1)), 1.0)))
    assert np.max(angle_deg) < 2.0
    assert p.restarts == 0
    assert any(e.text.startswith("imu: 4") and "250 Hz asked" in e.text for e in p.events)  # ~43 Hz: said
