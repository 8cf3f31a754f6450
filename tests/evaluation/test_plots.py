"""The eval figures say what they show: the track plot is drawn about home."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from vehicle_sim.evaluation import plots, runner  # noqa: E402
from vehicle_sim.evaluation.scenarios import resolve  # noqa: E402


def test_the_track_plot_has_home_at_its_origin_and_says_so(tmp_path, monkeypatch):
    scenario = dataclasses.replace(resolve("loop"), duration_s=20.0)
    run = runner.run(scenario, "srcdkf", seed=0)
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append((path.name, fig)) or path)
    plots._track(run, "loop", tmp_path)
    ax = dict(figures)["loop_track.png"].axes[0]
    assert ax.get_xlabel() == "east of home (m)" and ax.get_ylabel() == "north of home (m)"
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines["home (origin)"].get_xydata()[0]) == [0.0, 0.0]
    route_start = lines["planned route"].get_xydata()[0]  # the take-off point, where home was set
    assert np.hypot(*route_start) < 0.3
