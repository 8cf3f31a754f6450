"""`vehicle-sim companion` from the shell: replay output, errors, exit codes; `vehicle-sim run --companion`."""

from __future__ import annotations

from tests.companion.synth_tlog import LinkFaults, make_tlog
from vehicle_sim.cli import main


def test_replay_prints_rates_and_writes_the_csv(tmp_path, capsys):
    tlog = tmp_path / "f.tlog"
    make_tlog(tlog, LinkFaults(imu_every=5), duration_s=12.0)
    code = main(["companion", "--replay", str(tlog), "--profile", "sim", "--log", str(tmp_path / "e.csv")])
    out = capsys.readouterr().out
    assert code == 0
    assert "HIGHRES_IMU 50.0 Hz" in out and "GPS_RAW_INT 4.9 Hz" in out  # 12 s of a 50 Hz IMU, 5 Hz GPS
    assert "about the autopilot's origin" in out
    assert (tmp_path / "e.csv").read_text().count("\n") > 500


def test_bad_input_is_a_clear_error_not_a_traceback(tmp_path, capsys):
    (tmp_path / "junk.tlog").write_bytes(b"\x00" * 100)
    assert main(["companion", "--replay", str(tmp_path / "junk.tlog")]) == 2
    assert "no MAVLink messages" in capsys.readouterr().err
    assert main(["companion", "--replay", str(tmp_path / "missing.tlog")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["companion", "--replay", "x.tlog", "--gcs", "udpout:127.0.0.1:14550"]) == 2
    assert "--gcs needs a live link" in capsys.readouterr().err
    assert main(["companion", "--replay", "x.tlog", "--profile", str(tmp_path / "nope.toml")]) == 2
    assert "no such profile" in capsys.readouterr().err
    assert main(["companion", "--replay", "x.tlog", "--gps-delay-ms", "-5"]) == 2


def test_vehicle_run_refuses_a_bad_companion_url(capsys):
    assert main(["run", "--companion", "serial:/dev/null", "--gcs", "udpin:127.0.0.1:0",
                 "--api", "udpin:127.0.0.1:0"]) == 2
    assert "serial:/dev/null" in capsys.readouterr().err
