"""`groundnav` commands against a scripted vehicle on loopback UDP."""

import json

import pytest

from groundnav import cli
from groundnav.model import modes

from .link_fake_vehicle import FakeVehicle

FIXED_KEYS = {"sysid", "mode", "armed", "landed_state", "lat_deg", "lon_deg", "alt_rel_m", "battery", "gps",
              "estimator"}


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_status_json_prints_only_the_documented_object(capsys, in_tmp):
    with FakeVehicle(sysid=3, gps_test_ratio=1.8) as vehicle:
        code, out, err = run(capsys, "status", "--json", "--connect", vehicle.url, "--settle", "2")
    assert code == 0
    data = json.loads(out)
    assert FIXED_KEYS <= set(data)
    assert data["sysid"] == 3 and data["mode"] == "HOLD" and data["armed"] is False
    assert data["landed_state"] == "ON_GROUND"
    assert data["lat_deg"] == pytest.approx(47.3977419) and data["alt_rel_m"] == pytest.approx(5.5)
    assert data["battery"] == {"voltage_v": pytest.approx(16.1), "remaining_pct": 76.0,
                               "current_a": pytest.approx(9.0)}
    assert data["gps"]["fix_type"] == 3 and data["gps"]["satellites"] == 14
    est = data["estimator"]
    assert est["grade"] == "red" and est["ratios"]["gps_p_tr"] == pytest.approx(1.8)
    assert "GPS position rejected: test ratio 1.8" in est["findings"]
    assert "waiting for vehicle" in err


def test_status_json_fills_sensors_vibration_and_names_the_estimator_flags(capsys):
    with FakeVehicle(estimator_flags=631) as vehicle:
        code, out, _ = run(capsys, "status", "--json", "--connect", vehicle.url, "--settle", "2", "--no-log")
    assert code == 0
    data = json.loads(out)
    est = data["estimator"]
    assert est["flags"] == 631  # 1 + 2 + 4 + 16 + 32 + 64 + 512
    assert est["flag_names"] == ["ATTITUDE", "VELOCITY_HORIZ", "VELOCITY_VERT", "POS_HORIZ_ABS", "POS_VERT_ABS",
                                 "POS_VERT_AGL", "PRED_POS_HORIZ_ABS"]
    sensors = data["sensors"]
    assert sensors["health"]["3D_GYRO"] == "ok" and sensors["health"]["GPS"] == "ok"
    assert sensors["present"] == 0x1220FC2F
    vib = data["vibration"]
    assert vib["vibration_mps2"] == {"x": 3.5, "y": 4.0, "z": 6.5} and vib["clipping"] == [0, 2, 0]
    assert "Accelerometer 1 clipped 2 times" in vib["findings"]


def test_status_human_readable(capsys):
    with FakeVehicle() as vehicle:
        code, out, _ = run(capsys, "status", "--connect", vehicle.url, "--no-log", "--settle", "2")
    assert code == 0
    assert out.startswith("vehicle 1: HOLD  disarmed  ON_GROUND")
    assert "estimator GREEN" in out


def test_status_without_vehicle_fails_with_message(capsys):
    with FakeVehicle() as vehicle:
        port = vehicle.port
    code, out, err = run(capsys, "status", "--json", "--connect", f"udpout:127.0.0.1:{port}", "--wait", "0.5",
                         "--no-log")
    assert code == 1 and "no heartbeat from a vehicle" in err
    assert "no heartbeat from a vehicle" in json.loads(out)["error"]


def test_every_command_records_a_tlog_in_logs_by_default(capsys, in_tmp):
    with FakeVehicle() as vehicle:
        code, _, err = run(capsys, "arm", "--connect", vehicle.url)
    assert code == 0
    (log,) = (in_tmp / "logs").glob("*-arm.tlog")
    assert str(log.name) in err
    from pymavlink import mavutil

    reader = mavutil.mavlink_connection(str(log))
    types = set()
    while (msg := reader.recv_match()) is not None:
        types.add((msg.get_srcSystem(), msg.get_type()))
    assert (255, "COMMAND_LONG") in types and (1, "COMMAND_ACK") in types


def test_log_dir_and_no_log(capsys, in_tmp):
    with FakeVehicle() as vehicle:
        assert run(capsys, "hold", "--connect", vehicle.url, "--log-dir", "elsewhere")[0] == 0
        assert run(capsys, "hold", "--connect", vehicle.url, "--no-log")[0] == 0
    assert len(list((in_tmp / "elsewhere").glob("*-hold.tlog"))) == 1
    assert not (in_tmp / "logs").exists()


def test_arm_accepted_exits_zero_and_vehicle_arms(capsys):
    with FakeVehicle() as vehicle:
        code, out, _ = run(capsys, "arm", "--connect", vehicle.url, "--no-log")
        assert vehicle.armed
    assert code == 0 and out.strip() == "arm: ACCEPTED"


def test_rejected_command_exits_nonzero(capsys):
    with FakeVehicle(command_results={400: 1}) as vehicle:
        code, out, _ = run(capsys, "arm", "--connect", vehicle.url, "--no-log")
    assert code == 1 and "TEMPORARILY_REJECTED" in out


def test_a_refusal_reason_is_printed_once_and_older_texts_are_not(capsys):
    with FakeVehicle(command_results={400: 1}, refusal_texts={400: "Disarming denied: not landed"},
                     greeting_text="Takeoff to 5.0 m") as vehicle:
        code, out, err = run(capsys, "disarm", "--connect", vehicle.url, "--no-log")
    assert code == 1 and "TEMPORARILY_REJECTED" in out
    assert err.count("Disarming denied") == 1 and "Takeoff to" not in err


def test_lost_command_is_resent(capsys):
    with FakeVehicle(drop_first_commands=1) as vehicle:
        code, out, err = run(capsys, "land", "--connect", vehicle.url, "--no-log")
        confirmations = [m.confirmation for m in vehicle.commands_seen]
    assert code == 0 and confirmations == [0, 1]
    assert "resending" in err


def test_rtl_and_mode_switch_px4_modes(capsys):
    with FakeVehicle() as vehicle:
        assert run(capsys, "rtl", "--connect", vehicle.url, "--no-log")[0] == 0
        assert vehicle.custom_mode == modes.mode_from_name("RTL").custom_mode
        assert run(capsys, "mode", "posctl", "--connect", vehicle.url, "--no-log")[0] == 0
        assert vehicle.custom_mode == modes.mode_from_name("POSCTL").custom_mode


def test_takeoff_alt_is_sent_as_amsl_above_home(capsys):
    with FakeVehicle() as vehicle:
        code, _, _ = run(capsys, "takeoff", "--alt", "10", "--connect", vehicle.url, "--no-log")
        (takeoff,) = [m for m in vehicle.commands_seen if m.command == 22]
    assert code == 0 and takeoff.param7 == pytest.approx(498.0)  # home 488 m AMSL + 10 m


def test_bad_arguments_fail_cleanly(capsys):
    code, _, err = run(capsys, "mode", "warp", "--connect", "udpout:127.0.0.1:9", "--no-log")
    assert code == 1 and "unknown flight mode" in err
    code, _, err = run(capsys, "status", "--connect", "udpin:nonsense", "--no-log")
    assert code == 1 and "bad connection URL" in err


@pytest.mark.parametrize(("url", "problem"), [
    ("bogus:xyz", "unknown connection type 'bogus:'"),
    ("udpin:127.0.0.1:99999", "port 99999 is outside 0..65535"),
    ("udpout:127.0.0.1:abc", "port 'abc' is not a number"),
])
def test_a_bad_connect_url_says_what_is_wrong_and_what_is_accepted(capsys, url, problem):
    code, _, err = run(capsys, "status", "--connect", url, "--no-log", "--wait", "0.1")
    assert code == 1 and problem in err
    assert "expected udpin:HOST:PORT" in err and "serial DEVICE" in err
    assert "invalid literal" not in err and err.count("0..65535") <= 1


@pytest.mark.parametrize("argv", [
    [], ["status"], ["arm"], ["disarm"], ["takeoff"], ["land"], ["rtl"], ["hold"], ["mode"], ["bench"],
    ["mission"], ["mission", "upload"], ["mission", "download"], ["mission", "clear"], ["mission", "start"],
])
def test_every_command_has_help(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        cli.main([*argv, "--help"])
    assert exc.value.code == 0
    assert "usage: groundnav" in capsys.readouterr().out


def test_link_options_on_every_vehicle_command(capsys):
    for argv in (["status"], ["arm"], ["takeoff"], ["mission", "upload"], ["mission", "clear"]):
        with pytest.raises(SystemExit):
            cli.main([*argv, "--help"])
        out = capsys.readouterr().out
        assert "--connect URL" in out and "--log-dir DIR" in out and "--no-log" in out


def test_bench_writes_json(capsys, in_tmp, monkeypatch):
    from groundnav import bench

    monkeypatch.setattr(bench, "PROVIDERS", [("telemetry", "groundnav.bench.telemetry:measure_telemetry_ingest")])
    code, out, _ = run(capsys, "bench", "--repeats", "2", "--json", "out/bench.json")
    assert code == 0
    figures = json.loads((in_tmp / "out" / "bench.json").read_text())
    assert figures["telemetry_ingest_msgs_per_s"] > 0 and figures["repeats"] == 2
    assert set(figures["spread"]) == {"telemetry_ingest_msgs_per_s", "telemetry_ingest_wall_msgs_per_s",
                                      "telemetry_snapshot_us", "reference_workload_us"}
    assert "telemetry_ingest_msgs_per_s" in out


def test_action_help_keeps_px4_mode_names_capitalised(capsys):
    with pytest.raises(SystemExit):
        cli.main(["hold", "--help"])
    assert "PX4 Hold / AUTO.LOITER" in capsys.readouterr().out


def test_ui_start_with_a_bad_mission_names_the_file_once(tmp_path):
    from groundnav.commands.common import CommandFailed
    from groundnav.ui.cli import load_initial_mission

    bad = tmp_path / "bad.plan"
    bad.write_text('{"fileType": "Plan", "mission": ')
    with pytest.raises(CommandFailed) as err:
        load_initial_mission(bad)
    assert str(err.value).count(str(bad)) == 1 and "invalid JSON" in str(err.value)
    with pytest.raises(CommandFailed) as err:
        load_initial_mission(tmp_path / "missing.plan")
    assert str(err.value) == f"cannot open {tmp_path / 'missing.plan'}: No such file or directory"
