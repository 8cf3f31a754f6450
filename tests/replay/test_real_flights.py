"""The three real ArduCopter flights of ../shared/data/real-flights/ (no licence: never copied here).

Skipped cleanly when the folder is absent. Reading all three takes a few
seconds; the replay itself is a smoke run over a short window (the whole-flight
figures are measured locally, see the README's replay section).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import pytest

from tests.replay.test_replay import run_cli
from vehicle_sim.replay.formats import read_log

_REPO = Path(__file__).resolve().parents[2]
# ../shared/data/real-flights beside the checkout (or beside the folder of worktrees)
FLIGHTS = next((d / "shared" / "data" / "real-flights" for d in (_REPO.parent, _REPO.parent.parent)
                if (d / "shared" / "data" / "real-flights").is_dir()), _REPO.parent / "shared" / "data" / "real-flights")
pytestmark = pytest.mark.skipif(not FLIGHTS.is_dir(), reason="../shared/data/real-flights/ is not here")


def flight(name: str) -> Path:
    path = FLIGHTS / name
    if not path.is_file():
        pytest.skip(f"{name} is not in {FLIGHTS}")
    return path


@functools.cache
def read(name: str):
    return read_log(flight(name))


@pytest.mark.parametrize("name", [
    "arducopter_pxf_20141114_118.BIN", "arducopter_pxf_20150331_83.BIN", "arducopter_pxf_20141106_gps_issues.BIN"])
def test_every_real_flight_reads_with_the_autopilots_own_delay_and_the_ekf_as_reference(name):
    log = read(name)
    assert (log.gps_delay_s, log.gps_delay_source) == (pytest.approx(0.220), "EKF_POS_DELAY")
    assert (log.onboard.reference, log.second_opinion.reference) == ("EKF1 (EKF)", "ATT (DCM)")
    assert "EKF_POSNE_NOISE 0.5 m, EKF_VELNE_NOISE 0.5 m/s" in log.gps_accuracy
    assert any("holes in the data" in w for w in log.warnings)  # every one stops logging IMU for a while


def test_what_each_flight_lacks_is_said_once():
    gps_issues = read("arducopter_pxf_20141106_gps_issues.BIN")
    assert gps_issues.absent["mag"] == "MAG: every one of its 1392 magnetometer readings is zero"
    late = read("arducopter_pxf_20150331_83.BIN")
    # its compass logs its offsets and nothing else: a dead sensor
    assert late.absent["mag"] == "MAG: every one of its 786 magnetometer readings is the same"
    assert "IMU2 (a second IMU) is in the log; the replay uses the first" in late.warnings
    assert any(w.startswith("truncated DataFlash") for w in late.warnings)


def test_a_window_of_the_main_flight_replays_aligned_against_the_ekf(tmp_path, capsys):
    # 329 s is the log's first IMU sample; the vehicle is on the ground, at rest, until ~335 s
    code = run_cli(flight("arducopter_pxf_20141114_118.BIN"), "--to", "345", "--json", tmp_path / "m.json")
    out, err = capsys.readouterr()
    assert code == 0 and "Traceback" not in out + err
    assert "profile: real (auto: vibration" in out
    s = json.loads((tmp_path / "m.json").read_text())
    assert s["reference"] == "EKF1 (EKF)" and s["aligned_at_s"] is not None
    assert s["tilt_rmse_deg"] < 2.0 and s["gps_delay_ms"] == 220.0


def test_a_flight_with_a_stuck_compass_aligns_tilt_only_and_takes_its_heading_from_gps_velocity(tmp_path, capsys):
    # 20150331_83: its compass logs its offsets only; before this it exited 1 (no filter aligned)
    code = run_cli(flight("arducopter_pxf_20150331_83.BIN"), "--estimator", "ekf", "--to", "35",
                   "--json", tmp_path / "m.json")
    out, err = capsys.readouterr()
    assert code == 0 and "Traceback" not in out + err
    s = json.loads((tmp_path / "m.json").read_text())
    assert s["aligned_at_s"] is not None and s["heading_at_s"] is not None
    assert s["heading_at_s"] > s["aligned_at_s"]  # tilt first, the heading in flight
    assert s["fused"]["gps_p"] > 0 and s["yaw_rmse_deg"] is not None
