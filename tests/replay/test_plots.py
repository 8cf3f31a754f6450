"""The replay figures: time from the log's start, the SR-CDKF on top, no empty panels; x_realtime after a warm-up.

(The file names per log are checked where the command writes them, in test_replay.)"""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

from tests.replay.test_fixture_log import FIXTURE  # noqa: E402
from vehicle_sim.replay import command, plots, run  # noqa: E402
from vehicle_sim.replay.formats import read_log  # noqa: E402


@pytest.fixture(scope="module")
def drawn():
    log = read_log(FIXTURE)
    results = [run.replay(log, "srcdkf"), run.replay(log, "ekf")]
    return log, results, dict(plots.figures(log, results))


def test_time_runs_from_the_log_start_and_is_labelled_once(drawn):
    log, _, figs = drawn
    for fig in figs.values():
        labels = [ax.get_xlabel() for ax in fig.axes]
        assert labels[-1] == "time from the start of the log (s)" and labels.count(labels[-1]) == 1
        assert all(not label for label in labels[:-1])
    first = min(line.get_xdata()[0] for line in figs["attitude.png"].axes[0].get_lines())
    assert 0.0 <= first < 5.0  # not 1710773350 s: seconds from the log's first sample


def test_srcdkf_is_drawn_over_the_ekf(drawn):
    _, _, figs = drawn
    for fig in figs.values():
        for ax in fig.axes:
            z = {line.get_label().split()[0]: line.get_zorder() for line in ax.get_lines()
                 if line.get_label().startswith(("srcdkf", "ekf"))}
            if len(z) == 2:
                assert z["srcdkf"] > z["ekf"]


def test_only_sources_with_fusions_or_rejections_get_a_test_ratio_panel(drawn):
    _, results, figs = drawn
    panels = [ax.get_ylabel().split("\n")[0] for ax in figs["test_ratios.png"].axes]
    expected = [s for s in run.AID_SOURCES if any(r.events[s].t_s.size for r in results)]
    assert panels == expected and "gps_p" in panels
    assert all(any(line.get_xdata().size for line in ax.get_lines()) for ax in figs["test_ratios.png"].axes)
    assert "flow" not in panels and "hagl" not in panels  # the SITL log has neither sensor


def test_each_filter_kind_is_warmed_up_untimed_before_its_timed_run(drawn, monkeypatch, capsys):
    _, results, _ = drawn
    calls = []

    def spy(log, estimator="srcdkf", attitude="error15", t_from_s=None, t_to_s=None, config=None):
        calls.append((estimator, t_to_s is not None and t_from_s is not None))
        return results[("srcdkf", "ekf").index(estimator)]  # the replays already made: no need to fly again

    monkeypatch.setattr(run, "replay", spy)
    monkeypatch.setattr(run, "_warm", set())
    parser = command.argparse.ArgumentParser(prog="vehicle-sim")
    command.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["replay", str(FIXTURE), "--estimator", "both"])
    assert args.func(args) == 0
    # (kind, windowed): the warm-up stretch of each kind comes before its timed whole-log run
    assert calls == [("srcdkf", True), ("srcdkf", False), ("ekf", True), ("ekf", False)]
