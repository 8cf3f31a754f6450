"""`vehicle-sim fly`: the live closed-loop demo flight (world + SR-CDKF flight computer)."""

from __future__ import annotations

import re

from vehicle_sim.cli import main


def test_fly_completes_the_loop_and_lands_near_home(capsys):
    assert main(["fly"]) == 0
    out = capsys.readouterr().out
    assert "vehicle-sim fly: seed 0," in out  # the default seed of every command
    landed = re.search(r"landed at ([\d.]+) s, ([\d.]+) m from home; waypoints reached 4/4, mission complete", out)
    assert landed, out
    t_landed_s, from_home_m = float(landed[1]), float(landed[2])
    assert t_landed_s < 90.0 and from_home_m < 3.0
    lines = [ln for ln in out.splitlines() if re.match(r"\s+\d+\.\d (HOLD|TAKEOFF|MISSION|RTL|LAND) ", ln)]
    assert len(lines) >= int(t_landed_s)  # one line per simulated second, as it flies
    for seq in range(1, 5):
        assert f"Reached item {seq}" in out
    errors = re.search(r"max estimation error .*: ([\d.]+) m horizontal, ([\d.]+) m vertical", out)
    assert errors and float(errors[1]) < 5.0 and float(errors[2]) < 3.0


def test_fly_says_where_it_was_when_the_time_ran_out(capsys):
    assert main(["fly", "--duration", "8"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"time ran out at 8\.0 s \(--duration 8\) in MISSION, armed", out), out
    assert "mission not complete" in out


def test_fly_rejects_a_non_positive_duration(capsys):
    assert main(["fly", "--duration", "-1"]) == 2
    assert "--duration must be a positive number" in capsys.readouterr().out
