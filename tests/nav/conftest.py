"""Shared synthetic flights, generated once per test session."""

import pytest

from tests.nav.synth import SynthOptions, make_flight


@pytest.fixture(scope="session")
def nominal_flight():
    """40 s: 6 s still, take-off to 5 m, circling at 2 m/s."""
    return make_flight(SynthOptions(duration_s=40.0, seed=1))


@pytest.fixture(scope="session")
def short_flight():
    """20 s version for quick checks."""
    return make_flight(SynthOptions(duration_s=20.0, seed=2))
