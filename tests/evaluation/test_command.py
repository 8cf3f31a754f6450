import json
import sys

import pytest

from vehicle_sim.cli import main
from vehicle_sim.evaluation import monte_carlo, plots
from vehicle_sim.evaluation.command import parse_seeds

from tests.evaluation.test_runner import check_report


def test_eval_both_writes_two_reports_a_table_and_figures(tmp_path, capsys):
    out = tmp_path / "loop.json"
    figs = tmp_path / "figs"
    rc = main(["eval", "loop", "--estimator", "both", "--seed", "7", "--duration", "11",
               "--json", str(out), "--plots", str(figs)])
    assert rc == 0
    captured = capsys.readouterr()
    assert "mean track deviation (m), nav" in captured.out and "0.87" in captured.out
    assert "srcdkf" in captured.out and "ekf" in captured.out
    assert "simulated" in captured.err  # progress goes to stderr
    reports = json.loads(out.read_text())
    assert [r["estimator"] for r in reports] == ["srcdkf", "ekf"]
    for r in reports:
        assert r["seed"] == 7 and r["scenario"] == "loop"
        check_report(r, hover=False, mission=True, faults=False, nullable={"lap_time_s"})
    names = {p.name for p in figs.iterdir()}
    for est in ("srcdkf", "ekf"):
        assert {f"loop_{est}_track.png", f"loop_{est}_track_deviation.png", f"loop_{est}_estimation_error.png"} <= names
    assert all((figs / n).stat().st_size > 10_000 for n in names)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["eval", "nowhere"], "unknown scenario"),
        (["eval", "hover", "--estimator", "ekf", "--attitude", "additive16"], "error15 only"),
        (["eval", "hover", "--duration", "-3"], "--duration"),
        (["eval", "no_such_file.plan"], "cannot read"),
        (["eval", "hover", "--world-profile", "gritty"], "unknown world profile 'gritty'"),
        (["eval", "calibration", "--world-profile", "gritty"], "unknown --world-profile 'gritty'"),
    ],
)
def test_eval_bad_input_exits_2_with_a_reason(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_eval_seeds_flies_every_seed_with_both_filters_and_summarises_them(tmp_path, capsys):
    out = tmp_path / "mc.json"
    figs = tmp_path / "figs"
    rc = main(["eval", "loop", "--estimator", "both", "--seeds", "3,5", "--duration", "11",
               "--json", str(out), "--plots", str(figs)])
    assert rc == 0
    captured = capsys.readouterr()
    assert "seeds 3,5 (2 runs)" in captured.out and "srcdkf mean" in captured.out and "ekf max" in captured.out
    assert "epochs inside the band" in captured.out
    assert "seed 5 (2/2)" in captured.err and "averaged NEES only" in captured.err
    mc = json.loads(out.read_text())
    assert set(mc) == {"scenario", "seeds", "reports", "monte_carlo"} and mc["seeds"] == [3, 5]
    assert [(r["estimator"], r["seed"]) for r in mc["reports"]] == [("srcdkf", 3), ("ekf", 3), ("srcdkf", 5), ("ekf", 5)]
    for r in mc["reports"]:
        check_report(r, hover=False, mission=True, faults=False, nullable={"lap_time_s"})
    assert set(mc["monte_carlo"]) == {"srcdkf", "ekf"}
    for est, s in mc["monte_carlo"].items():
        mine = [r for r in mc["reports"] if r["estimator"] == est]
        assert s["runs"] == 2 and s["seeds"] == [3, 5] and s["estimator"] == est
        assert s["nees_mc_band"] == pytest.approx(list(monte_carlo.mc_band(2, 15)))
        assert 0.0 <= s["nees_mc_band_fraction"] <= 1.0 and s["nees_mc_mean"] > 0.0
        assert set(s["nees_mc_block_band_fraction"]) == {"position", "velocity", "attitude"}
        assert 0 < s["epochs"] <= min(r["estimation"]["epochs"] for r in mine)
        h = [r["estimation"]["horizontal_rmse_m"] for r in mine]
        assert s["across_seeds"]["horizontal_rmse_m"] == pytest.approx(
            {"mean": sum(h) / 2, "min": min(h), "max": max(h), "runs": 2})
        assert {"velocity_rmse_mps", "attitude_rmse_deg", "mean_track_deviation_true_m", "landed"} <= set(s["across_seeds"])
        assert "hover_true_max_horizontal_m" not in s["across_seeds"]  # the loop has no scored hold
    assert sorted(p.name for p in figs.iterdir()) == ["loop_ekf_mc_nees.png", "loop_srcdkf_mc_nees.png"]
    # A per-seed report is the single-seed run's report: same seed, same sensor streams, same figures.
    single = tmp_path / "single.json"
    assert main(["eval", "loop", "--estimator", "ekf", "--seed", "5", "--duration", "11", "--json", str(single)]) == 0
    alone = json.loads(single.read_text())
    for key in ("estimation", "mission", "hover", "faults", "sim_duration_s", "exit_reason"):
        assert mc["reports"][3][key] == alone[key], key


def test_seeds_spec_takes_single_seeds_and_inclusive_ranges():
    assert parse_seeds("0-2,7") == (0, 1, 2, 7)
    assert parse_seeds(" 4 , 9-10") == (4, 9, 10)


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        ("0-x", "'0-x' is not a seed"),
        ("2,4-y", "'4-y' in '2,4-y' is not a seed"),
        ("3,,4", "'' in '3,,4' is not a seed"),
        ("-2", "is not a seed"),
        ("7-3", "runs backwards (write 3-7)"),
        ("0-3,2", "seed 2 is listed more than once"),
        ("0-5000", "more than 1000 seeds"),
    ],
)
def test_a_malformed_seeds_spec_is_a_usage_error_naming_the_bad_item(seeds, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", "loop", f"--seeds={seeds}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--seeds" in err and message in err


def test_seed_and_seeds_together_are_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["eval", "loop", "--seed", "1", "--seeds", "0-3"])
    assert exc.value.code == 2
    assert "not allowed with argument --seed" in capsys.readouterr().err


def test_plots_without_matplotlib_say_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(RuntimeError, match=r"pip install 'groundnav\[plots\]'"):
        plots.require_matplotlib()
