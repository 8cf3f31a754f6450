import io
import socket
import threading
import time

import pytest

from tests.mavlink.scripted_vehicle import ScriptedVehicle
from vehicle_sim.mavlink.boot import BootFailed, boot
from vehicle_sim.mavlink.runner import Runner, SimulationFailed
from vehicle_sim.mavlink.streams import LinkKind
from vehicle_sim.mavlink.transport import Link, parse_url
from vehicle_sim.mavlink.wire import Encoder, mav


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


def _run_briefly(runner: Runner, action, settle_s: float = 0.5) -> None:
    stop = threading.Event()
    thread = threading.Thread(target=runner.run, args=(stop,), daemon=True)
    thread.start()
    try:
        action()
        time.sleep(settle_s)
    finally:
        stop.set()
        thread.join(5.0)


def test_bytes_from_many_source_ports_make_no_peers_only_valid_mavlink_does():
    link = _link()
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 1.0, io.StringIO())
    strangers = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(300)]
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    heartbeat = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)

    def flood() -> None:
        gcs.sendto(Encoder(255, 190).pack(heartbeat), ("127.0.0.1", link.local_port))
        for s in strangers:
            s.sendto(b"\x00", ("127.0.0.1", link.local_port))

    try:
        _run_briefly(runner, flood)
        assert link.peers == (gcs.getsockname(),)  # each stranger was a peer costing a send per frame
    finally:
        for s in [*strangers, gcs]:
            s.close()
        link.close()


def test_a_closed_tcp_connection_frees_its_parser():
    link = Link(parse_url("tcpin:127.0.0.1:0"))
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 1.0, io.StringIO())
    heartbeat = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)

    def connections() -> None:
        for _ in range(20):
            with socket.create_connection(("127.0.0.1", link.local_port), timeout=2.0) as client:
                client.sendall(Encoder(255, 190).pack(heartbeat))
                time.sleep(0.02)

    try:
        _run_briefly(runner, connections)
        assert runner.endpoint.open_streams == 0  # was one leaked parser per connection
    finally:
        link.close()


def test_run_refuses_a_port_in_use_and_a_key_file_others_can_read(tmp_path, capsys):
    from vehicle_sim.cli import main

    held = _link()
    port = held.local_port
    try:
        code = main(["run", "--gcs", f"udpin:127.0.0.1:{port}", "--api", "udpin:127.0.0.1:0"])
    finally:
        held.close()
    assert code == 2 and f"port {port} is already in use" in capsys.readouterr().err
    key = tmp_path / "key"
    key.write_text("passphrase\n")
    key.chmod(0o644)
    assert main(["run", "--signing-key", str(key), "--gcs", "udpin:127.0.0.1:0"]) == 2
    assert "too open" in capsys.readouterr().err


def test_status_line_says_signed_and_counts_refusals_per_reason():
    from vehicle_sim.mavlink.signing import SigningPolicy, key_from_passphrase

    link = _link()
    runner = Runner(ScriptedVehicle(), [link], [LinkKind.GCS], 1.0, io.StringIO(),
                    SigningPolicy(key_from_passphrase("p"), time.time))
    arm = mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    try:
        runner.endpoint.receive(0, Encoder(255, 190).pack(arm), 0.0)
        line = runner.status_line(0.0)
    finally:
        link.close()
    assert line.endswith(" signed refused=1 (1 unsigned)")
