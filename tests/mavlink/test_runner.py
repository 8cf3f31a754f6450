import io
import threading

import pytest

from tests.mavlink.scripted_vehicle import ScriptedVehicle
from vehicle_sim.mavlink.boot import BootFailed, boot
from vehicle_sim.mavlink.runner import Runner, SimulationFailed
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url


class Exploding(ScriptedVehicle):
    def step(self, dt_s=None):
        if self.t_s > 0.05:
            raise FloatingPointError("NaN in the state")
        super().step(dt_s)


def _link() -> Link:
    return Link(parse_url("udpin:127.0.0.1:0"))


def test_a_simulation_error_ends_the_loop_naming_when_and_what():
    link = _link()
    out = io.StringIO()
    try:
        with pytest.raises(SimulationFailed, match="FloatingPointError: NaN in the state"):
            Runner(Exploding(), [link], [LinkKind.GCS], 4.0, out).run(threading.Event())
    finally:
        link.close()
    assert "vehicle-sim: ready" in out.getvalue()


def test_boot_reports_a_failing_build_with_its_cause():
    link = _link()

    def build():
        raise ValueError("params.txt: MIS_TAKEOFF_ALT: 1000.0 outside [0.5, 100.0] m")

    try:
        with pytest.raises(BootFailed, match="ValueError: params.txt"):
            boot([link], build, threading.Event())
    finally:
        link.close()


def test_status_line_says_the_speed_really_reached():
    link = _link()
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 50.0, io.StringIO())
    runner.achieved_speed = 12.5
    try:
        line = runner.status_line(0.0)
    finally:
        link.close()
    assert "x12.50 (asked x50)" in line and "AUTO_LOITER disarmed" in line
