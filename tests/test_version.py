"""`--version` on both commands and their subcommands, equal to the project's version."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import groundnav
import vehicle_sim
from groundnav import cli as groundnav_cli
from vehicle_sim import cli as vehicle_sim_cli

VERSION = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]["version"]


def test_both_packages_carry_the_project_version():
    assert groundnav.__version__ == vehicle_sim.__version__ == VERSION


@pytest.mark.parametrize("argv", [["--version"], ["eval", "--version"], ["run", "--version"]])
def test_vehicle_sim_version(capsys, argv):
    with pytest.raises(SystemExit) as done:
        vehicle_sim_cli.main(argv)
    assert done.value.code == 0 and capsys.readouterr().out == f"vehicle-sim {VERSION}\n"


@pytest.mark.parametrize("argv", [["--version"], ["status", "--version"], ["mission", "upload", "--version"]])
def test_groundnav_version(capsys, argv):
    with pytest.raises(SystemExit) as done:
        groundnav_cli.main(argv)
    assert done.value.code == 0 and capsys.readouterr().out == f"groundnav {VERSION}\n"
