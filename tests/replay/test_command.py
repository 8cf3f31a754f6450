"""`vehicle-sim replay` is registered in the real CLI and fails cleanly from the console."""

from __future__ import annotations

import subprocess
import sys

from vehicle_sim.cli import build_parser
from vehicle_sim.replay.command import csv_paths


def test_replay_is_a_vehicle_sim_subcommand_with_its_options():
    args = build_parser().parse_args([
        "replay", "flight.BIN", "--estimator", "both", "--attitude", "additive16", "--out", "o.csv",
        "--json", "m.json", "--plots", "p", "--from", "10", "--to", "20.5", "--gps-delay-ms", "120",
    ])
    assert (args.log, args.estimator, args.attitude, args.out, args.json, args.plots) == (
        "flight.BIN", "both", "additive16", "o.csv", "m.json", "p")
    assert (args.t_from_s, args.t_to_s, args.gps_delay_ms) == (10.0, 20.5, 120.0)
    assert callable(args.func)


def test_both_estimators_write_one_csv_each_next_to_the_requested_name():
    assert [p.name for p in csv_paths("out/est.csv", ["srcdkf"])] == ["est.csv"]
    assert [p.name for p in csv_paths("out/est.csv", ["srcdkf", "ekf"])] == ["est_srcdkf.csv", "est_ekf.csv"]


def test_console_run_on_a_non_log_prints_one_error_line_and_exits_2(tmp_path):
    bad = tmp_path / "notes.ulg"
    bad.write_text("just some text\n")
    proc = subprocess.run([sys.executable, "-m", "vehicle_sim", "replay", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.startswith("vehicle-sim replay: error: notes.ulg: not a PX4 ULog")
    assert "Traceback" not in proc.stderr
