"""`vehicle-sim fly`: the headless scripted demo flight."""

from __future__ import annotations

import time

from vehicle_sim.cli import main
from vehicle_sim.world.world import World


def test_fly_takes_off_flies_and_lands_quickly(capsys):
    World().advance(0.004, [0.0] * 4)  # compile (or load) the kernels outside the timing
    start = time.perf_counter()
    assert main(["fly", "--seed", "1", "--duration", "20"]) == 0
    wall = time.perf_counter() - start
    out = capsys.readouterr().out
    assert "landed at" in out and "takeoff" in out and "mission" in out
    assert "imu 250 Hz" in out and "gps 10 Hz" in out
    assert wall < 10.0


def test_fly_reports_when_time_runs_out_in_the_air(capsys):
    assert main(["fly", "--duration", "4"]) == 0
    assert "time ran out in phase takeoff" in capsys.readouterr().out


def test_fly_rejects_a_non_positive_duration(capsys):
    assert main(["fly", "--duration", "-1"]) == 2
