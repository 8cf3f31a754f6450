"""The ``--world-profile`` option shared by `vehicle-sim run`, `eval` and `fly`.

Kept free of heavy imports so ``--help`` stays fast; the value is checked
against `vehicle_sim.scenario.WORLD_PROFILES` when the command runs.
"""

from __future__ import annotations

import argparse


def add_world_profile_option(p: argparse.ArgumentParser) -> None:
    """Add ``--world-profile NAME`` (default: the scenario's ``[world] profile``, else paper)."""
    p.add_argument("--world-profile", default=None, metavar="NAME",
                   help="sensor world: paper (the paper's clean sensors) or realistic (vibration, motor "
                   "interference, a real receiver's GPS); overrides the scenario's [world] profile")  # fmt: skip
