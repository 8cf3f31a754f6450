"""`vehicle-sim campaign`: bad input is a clear error and exit code 2, never a traceback."""

from __future__ import annotations

from vehicle_sim import cli


def test_bad_input_is_named_and_exits_2(capsys, tmp_path):
    assert cli.main(["campaign", "nosuch"]) == 2
    assert "no shipped campaign" in capsys.readouterr().err
    assert cli.main(["campaign", "smoke", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"]) == 2
    assert "--workers sizes the local cluster" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('scenario = "loop"\n[sample]\nwind = 3\n')
    assert cli.main(["campaign", str(bad)]) == 2
    assert "unknown parameter 'wind'" in capsys.readouterr().err
