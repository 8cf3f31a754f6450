"""Replay end to end: the estimators on real and synthetic logs, CSV / JSON / plots, CLI errors."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math

import numpy as np
import pytest

from tests.replay.synthetic import stationary_dataflash, stationary_ulog
from tests.replay.test_fixture_log import FIXTURE
from vehicle_sim.replay import command, report
from vehicle_sim.replay.formats import read_log
from vehicle_sim.replay.metrics import compare
from vehicle_sim.replay.report import STATE_COLUMNS, STATUS_COLUMNS
from vehicle_sim.replay.run import replay

JSON_KEYS = {"log", "duration_s", "estimator", "tilt_rmse_deg", "yaw_rmse_deg", "hpos_rmse_m",
             "vpos_rmse_m", "vel_rmse_mps", "rejected", "origin"}


def run_cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="vehicle-sim")
    command.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["replay", *map(str, argv)])
    return args.func(args)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(c) for c in r] for r in rows[1:]])


@pytest.fixture(scope="module")
def fixture_run(tmp_path_factory):
    """Both estimators over the PX4 SITL fixture, through the command line."""
    out = tmp_path_factory.mktemp("fixture")
    code = run_cli(FIXTURE, "--estimator", "both", "--out", out / "est.csv", "--json", out / "m.json",
                   "--plots", out / "plots")
    return code, out


@pytest.mark.xdist_group("replay_fixture")
def test_fixture_replays_end_to_end_with_both_estimators(fixture_run):
    code, out = fixture_run
    assert code == 0
    summaries = json.loads((out / "m.json").read_text())
    assert [s["estimator"] for s in summaries] == ["srcdkf", "ekf"]
    for s in summaries:
        assert JSON_KEYS <= s.keys()
        assert s["duration_s"] == pytest.approx(31.13, abs=0.05)
        # against EKF2 on the same flight: attitude within 2 deg tilt, horizontal position within 1 m
        assert s["tilt_rmse_deg"] < 2.0
        assert s["hpos_rmse_m"] < 1.0
        assert s["yaw_rmse_deg"] < 5.0 and s["vpos_rmse_m"] < 1.0 and s["vel_rmse_mps"] < 0.5
        assert s["origin"]["lat_deg"] == pytest.approx(47.3977, abs=1e-3)
        assert s["origin"]["lon_deg"] == pytest.approx(8.5456, abs=1e-3)
        assert set(s["rejected"]) == {"gps_p", "gps_v", "mag", "baro", "flow", "accel", "hagl"}
        assert s["fused"]["gps_p"] > 300 and s["fused"]["mag"] > 300


@pytest.mark.xdist_group("replay_fixture")
def test_csv_has_the_exact_header_and_only_numeric_cells(fixture_run):
    _, out = fixture_run
    for kind in ("srcdkf", "ekf"):
        path = out / f"est_{kind}.csv"
        text = path.read_text()
        assert text.startswith("t_s,q_w,q_x,q_y,q_z,n_m,e_m,d_m,vn_mps,ve_mps,vd_mps,")
        assert ",," not in text and not any(line.endswith(",") for line in text.splitlines())
        header, rows = read_csv(path)
        assert tuple(header) == STATE_COLUMNS + STATUS_COLUMNS
        assert rows.shape == (7783, len(header))
        t = rows[:, 0]
        assert t[0] == pytest.approx(1710773350.354) and t[-1] == pytest.approx(1710773381.482)
        assert np.all(np.diff(t) > 0)
        aligned = np.isfinite(rows[:, 1])
        assert aligned.mean() > 0.8
        np.testing.assert_allclose(np.linalg.norm(rows[aligned, 1:5], axis=1), 1.0, atol=1e-6)
        assert np.isfinite(rows[-1, 5:11]).all()


@pytest.mark.xdist_group("replay_fixture")
def test_plots_are_written_as_png(fixture_run):
    _, out = fixture_run
    for name in ("attitude.png", "position.png", "velocity.png", "test_ratios.png"):
        path = out / "plots" / f"{FIXTURE.stem}_{name}"  # named after the log: the next replay keeps them
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("attitude", ["error15", "additive16"])
def test_srcdkf_attitude_modes_track_a_stationary_dataflash_log(tmp_path, attitude):
    path = tmp_path / "still.BIN"
    path.write_bytes(stationary_dataflash())
    log = read_log(path)
    result = replay(log, "srcdkf", attitude)
    metrics = compare(result, log.onboard)
    assert metrics.tilt_rmse_deg < 0.5
    assert metrics.yaw_rmse_deg < 1.0
    assert metrics.hpos_rmse_m < 0.5
    assert result.origin is not None and result.origin[0] == pytest.approx(47.3977, abs=1e-4)
    assert log.gps_delay_source == "EK3_GPS_DELAY"


def test_log_without_position_aiding_is_attitude_only(tmp_path):
    path = tmp_path / "nogps.ulg"
    path.write_bytes(stationary_ulog(with_gps=False))
    code = run_cli(path, "--json", tmp_path / "m.json", "--out", tmp_path / "e.csv")
    assert code == 0
    summary = json.loads((tmp_path / "m.json").read_text())
    assert isinstance(summary, dict)
    assert summary["origin"] is None
    assert summary["hpos_rmse_m"] is None and summary["vel_rmse_mps"] is None
    assert summary["tilt_rmse_deg"] < 0.5
    _, rows = read_csv(tmp_path / "e.csv")
    assert np.isnan(rows[:, 5:11]).all()
    assert np.isfinite(rows[-1, 1:5]).all()


def test_from_to_window_limits_the_rows_to_the_log_clock_interval(tmp_path):
    path = tmp_path / "nogps.ulg"
    path.write_bytes(stationary_ulog(duration_s=7.0, with_gps=False))
    code = run_cli(path, "--from", 21.0, "--to", 27.5, "--out", tmp_path / "e.csv")
    assert code == 0
    _, rows = read_csv(tmp_path / "e.csv")
    assert rows[0, 0] == pytest.approx(21.0) and rows[-1, 0] == pytest.approx(26.996)


def test_window_without_imu_data_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "nogps.ulg"
    path.write_bytes(stationary_ulog(duration_s=2.0, with_gps=False))
    assert run_cli(path, "--from", 100.0) == 2
    err = capsys.readouterr().err
    assert "no IMU samples between --from/--to" in err and "20.000 to 21.996 s" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("content, code, message", [
    (b"", 2, "error: bad.ulg: the file is empty"),
    (b"hello world, this is not a log", 2, "error: bad.ulg: not a PX4 ULog"),
    # a ULog, but cut before any data: nothing at all can be estimated
    (b"ULog\x01\x12\x35\x01" + bytes(8) + b"\x10\x00F", 1, "nothing to estimate: bad.ulg: truncated ULog"),
])
def test_unreadable_logs_exit_with_a_clear_message_and_no_traceback(tmp_path, capsys, content, code, message):
    path = tmp_path / "bad.ulg"
    path.write_bytes(content)
    assert run_cli(path) == code
    err = capsys.readouterr().err
    assert err.startswith(f"vehicle-sim replay: {message}")
    assert "Traceback" not in err


def test_ekf_with_additive16_is_refused_clearly(tmp_path, capsys):
    path = tmp_path / "x.ulg"
    path.write_bytes(stationary_ulog(duration_s=1.0, with_gps=False))
    assert run_cli(path, "--estimator", "ekf", "--attitude", "additive16") == 2
    assert "error15 attitude only" in capsys.readouterr().err


def test_missing_matplotlib_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    path = tmp_path / "nogps.ulg"
    path.write_bytes(stationary_ulog(duration_s=6.0, with_gps=False))
    assert run_cli(path, "--plots", tmp_path / "p") == 2
    assert "pip install groundnav[plots]" in capsys.readouterr().err


def test_unwritable_output_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "nogps.ulg"
    path.write_bytes(stationary_ulog(duration_s=6.0, with_gps=False))
    assert run_cli(path, "--out", tmp_path / "missing_dir" / "e.csv") == 2
    assert "cannot write" in capsys.readouterr().err


def test_gps_delay_override_reaches_the_samples(tmp_path):
    path = tmp_path / "g.ulg"
    path.write_bytes(stationary_ulog(duration_s=1.0))
    log = read_log(path, gps_delay_ms=250.0)
    g = next(s for s in log.samples if hasattr(s, "t_pps_s"))
    assert g.t_s - g.t_pps_s == pytest.approx(0.25)
    assert math.isclose(log.gps_delay_s, 0.25)


def test_a_log_the_filter_cannot_align_on_says_so(tmp_path, capsys):
    from tests.replay.test_formats import dataflash_bytes

    path = tmp_path / "imu_only.bin"
    path.write_bytes(dataflash_bytes())  # 50 ms of IMU, no magnetometer
    assert run_cli(path, "--json", tmp_path / "m.json") == 1
    out, err = capsys.readouterr()
    assert "absent: mag (not in the log)" in out
    why = "no magnetometer data: not in the log; a tilt-only alignment needs 3.0 s of IMU data, the last 1.0 s steady"
    assert f"srcdkf: the filter never aligned ({why})" in out
    assert err.endswith(f"vehicle-sim replay: nothing to estimate: imu_only.bin: no filter aligned ({why})\n")
    assert json.loads((tmp_path / "m.json").read_text())["tilt_rmse_deg"] is None


def test_csv_text_is_numpys_savetxt_of_the_history_across_write_blocks(tmp_path):
    path = tmp_path / "still.ulg"
    path.write_bytes(stationary_ulog(duration_s=9.0))
    result = replay(read_log(path))
    assert result.t_s.size > report._CSV_BLOCK_ROWS  # more than one formatting block
    report.write_csv(tmp_path / "est.csv", result)
    header, rows = read_csv(tmp_path / "est.csv")
    ratio_fused = np.stack([result.aid_ratio, result.aid_fused], axis=2).reshape(result.t_s.size, -1)
    table = np.column_stack([result.t_s, result.q_wxyz, result.pos_ned_m, result.vel_ned_mps, result.flags,
                             result.valid, np.where(np.isfinite(result.accuracy_m), result.accuracy_m, np.nan),
                             ratio_fused])
    expected = io.StringIO()
    np.savetxt(expected, table, fmt=report._FORMATS, delimiter=",", header=",".join(header), comments="")
    assert (tmp_path / "est.csv").read_text() == expected.getvalue()


def test_madgwick_baseline_recovers_the_synthetic_attitude_and_stands_beside_the_filter(tmp_path, capsys):
    pytest.importorskip("ahrs")
    from tests.replay.synthetic import attitude
    from vehicle_sim.replay.baseline import madgwick
    from vehicle_sim.replay.metrics import tilt_error_rad

    path = tmp_path / "still.ulg"
    path.write_bytes(stationary_ulog(duration_s=6.0))
    log = read_log(path)
    base = madgwick(log)
    q, _ = attitude()
    assert np.degrees(tilt_error_rad(base.q_wxyz[-1:], q[None])) < 0.05
    assert run_cli(path, "--json", tmp_path / "m.json") == 0
    assert "  madgwick  marg" in capsys.readouterr().out
    summary = json.loads((tmp_path / "m.json").read_text())
    assert summary["baseline"]["filter"] == "madgwick" and summary["baseline"]["tilt_rmse_deg"] < 0.1
    assert 0.7 < summary["aligned_fraction"] < 1.0  # the first second is the filter's alignment
