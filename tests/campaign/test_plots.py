"""The campaign PNGs from crafted rows: CDFs, the strongest parameter, the averaged NEES."""

from __future__ import annotations

import pytest

from vehicle_sim.campaign import plots, spec, summary

from tests.campaign.test_summary import _rows

pytest.importorskip("matplotlib")


def test_figures_are_written_and_pick_the_parameter_that_moves_the_figure(tmp_path):
    rows = _rows()
    flown = [r for r in rows if r["error"] is None]
    for r in flown:
        r["param.noise"] = 1.0 + 0.01 * ((r["run"] * 7) % 5)  # unrelated to the track deviation
    assert plots.strongest_parameter(flown, "mission.max_track_deviation_true_m") == ("param.wind_speed_mps", pytest.approx(1.0))
    s = summary.summarise(rows, spec.load("smoke"), 13)
    written = plots.write_all(rows, s, spec.load("smoke"), tmp_path)
    names = sorted(p.name for p in written)
    assert names == ["error_cdf.png", "max_track_deviation_true_m_vs_wind_speed_mps.png",
                     "smoke_ekf_mc_nees.png", "smoke_srcdkf_mc_nees.png"]
    assert all(p.stat().st_size > 1000 for p in written)
