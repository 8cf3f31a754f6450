"""The station's protocol driver: pumping a sans-IO machine over a real link."""

import time

import pytest

from groundnav.config import Config, with_overrides
from groundnav.link import messages as mav
from groundnav.station import Station

from .link_fake_vehicle import FakeVehicle


class Pinger:
    """Sends one COMMAND_LONG and finishes on its ACK; can fake a Ctrl-C from `on_tick`."""

    def __init__(self, interrupt_after_ticks=None):
        self.ticks = 0
        self.interrupt_after_ticks = interrupt_after_ticks
        self.done = False
        self.result = None

    def _command(self):
        return mav.make("COMMAND_LONG", target_system=1, target_component=1, command=400, confirmation=0,
                        param1=1, param2=0, param3=0, param4=0, param5=0, param6=0, param7=0)

    def start(self, now_s):
        return [self._command()]

    def on_message(self, msg, now_s):
        if msg.get_type() == "COMMAND_ACK" and self.interrupt_after_ticks is None:
            self.done, self.result = True, "acked"
        return []

    def on_tick(self, now_s):
        self.ticks += 1
        if self.interrupt_after_ticks is not None and self.ticks >= self.interrupt_after_ticks:
            raise KeyboardInterrupt
        return []

    def cancel(self, now_s):
        return [mav.make("MISSION_ACK", target_system=1, target_component=1, type=15, mission_type=0)]


def station_for(vehicle):
    return Station.open(with_overrides(Config(), link={"url": vehicle.url}, log={"enabled": False}), "test")


def test_run_drives_a_machine_to_its_result():
    with FakeVehicle() as vehicle, station_for(vehicle) as station:
        assert station.wait_vehicle(3.0) == 1
        assert station.run(Pinger(), timeout_s=5.0) == "acked"
        assert station.snapshot(1).mode == "HOLD"


def test_interrupt_sends_the_machines_cancel_messages():
    with FakeVehicle() as vehicle, station_for(vehicle) as station:
        assert station.wait_vehicle(3.0) == 1
        with pytest.raises(KeyboardInterrupt):
            station.run(Pinger(interrupt_after_ticks=3), timeout_s=5.0)
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and not any(m.get_type() == "MISSION_ACK" for m in vehicle.received):
            time.sleep(0.01)
    assert any(m.get_type() == "MISSION_ACK" and m.type == 15 for m in vehicle.received)


def test_run_raises_timeout_for_a_machine_that_never_finishes():
    class Never(Pinger):
        def on_message(self, msg, now_s):
            return []

    with FakeVehicle() as vehicle, station_for(vehicle) as station:
        assert station.wait_vehicle(3.0) == 1
        with pytest.raises(TimeoutError):
            station.run(Never(), timeout_s=0.3)
