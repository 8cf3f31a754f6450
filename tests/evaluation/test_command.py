import json
import sys

import pytest

from vehicle_sim.cli import main
from vehicle_sim.evaluation import plots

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
    ],
)
def test_eval_bad_input_exits_2_with_a_reason(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_plots_without_matplotlib_say_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(RuntimeError, match=r"pip install 'groundnav\[plots\]'"):
        plots.require_matplotlib()
