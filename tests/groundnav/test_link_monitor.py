"""Link quality bookkeeping on a fake clock."""

from groundnav.link import messages as mav
from groundnav.link.monitor import LinkEventKind, LinkMonitor


class Vehicle:
    def __init__(self, sysid=1, mav_type=2, autopilot=12):
        self.enc = mav.Encoder(sysid, 1)
        self.parser = mav.Parser()
        self.mav_type = mav_type
        self.autopilot = autopilot

    def heartbeat(self):
        return self._roundtrip(mav.make("HEARTBEAT", type=self.mav_type, autopilot=self.autopilot, base_mode=1,
                                        custom_mode=0, system_status=3, mavlink_version=3))

    def attitude(self):
        return self._roundtrip(mav.make("ATTITUDE", time_boot_ms=0, roll=0.0, pitch=0.0, yaw=0.0, rollspeed=0.0,
                                        pitchspeed=0.0, yawspeed=0.0))

    def _roundtrip(self, msg):
        return self.parser.feed(self.enc.encode(msg))[0]


def test_first_heartbeat_reports_found():
    mon, v = LinkMonitor(3.0), Vehicle()
    events = mon.on_message(v.heartbeat(), 0.0)
    assert [e.kind for e in events] == [LinkEventKind.FOUND]
    assert mon.vehicles() == [1]


def test_link_lost_only_after_timeout_then_regained():
    mon, v = LinkMonitor(heartbeat_timeout_s=3.0), Vehicle()
    mon.on_message(v.heartbeat(), 0.0)
    assert mon.on_tick(2.9) == []
    lost = mon.on_tick(3.05)
    assert [e.kind for e in lost] == [LinkEventKind.LOST]
    assert lost[0].heartbeat_age_s > 3.0
    assert mon.on_tick(4.0) == []  # reported once
    assert not mon.stats(1, 4.0).connected
    regained = mon.on_message(v.heartbeat(), 5.0)
    assert [e.kind for e in regained] == [LinkEventKind.REGAINED]
    assert regained[0].heartbeat_age_s == 5.0
    stats = mon.stats(1, 5.0)
    assert stats.connected and stats.lost_count == 1


def test_sequence_gaps_count_as_loss():
    mon, v = LinkMonitor(), Vehicle()
    msgs = [v.attitude() for _ in range(10)]
    for i, msg in enumerate(msgs):
        if i not in (3, 4, 7):
            mon.on_message(msg, 0.0)
    stats = mon.stats(1, 0.0)
    assert stats.messages_received == 7 and stats.messages_lost == 3
    assert abs(stats.loss_pct - 30.0) < 1e-9


def test_sequence_wraparound_is_not_loss():
    mon, v = LinkMonitor(), Vehicle()
    for _ in range(600):
        mon.on_message(v.attitude(), 0.0)
    assert mon.stats(1, 0.0).messages_lost == 0


def test_message_rates_per_type_over_window():
    mon, v = LinkMonitor(rate_window_s=1.0), Vehicle()
    mon.on_tick(0.0)
    for i in range(50):
        mon.on_message(v.attitude(), i * 0.02)
    mon.on_message(v.heartbeat(), 0.5)
    mon.on_tick(1.0)
    stats = mon.stats(1, 1.0)
    assert abs(stats.rates_hz["ATTITUDE"] - 50.0) < 1e-9
    assert abs(stats.rates_hz["HEARTBEAT"] - 1.0) < 1e-9
    assert abs(stats.total_rate_hz - 51.0) < 1e-9


def test_gcs_heartbeats_are_not_vehicles():
    mon = LinkMonitor()
    events = mon.on_message(Vehicle(sysid=245, mav_type=6, autopilot=8).heartbeat(), 0.0)
    assert events == [] and mon.vehicles() == []
    assert mon.stats(245, 0.0).heartbeat_age_s == float("inf")
