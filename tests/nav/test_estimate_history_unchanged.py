"""The recorded reference flight still gives the recorded estimates (the change indication).

A numerical change anywhere in the estimator shows here; regenerate the file with
``python -m tests.nav.reference_stream`` only for an intended change.
"""

import numpy as np
import pytest

from tests.nav import reference_stream as ref


@pytest.fixture(scope="module")
def reference():
    d = np.load(ref.PATH)
    return d, ref.unpack(d)


@pytest.mark.parametrize("variant", sorted(ref.VARIANTS))
def test_estimate_history_matches_the_change_indication_file(reference, variant):
    d, samples = reference
    got = ref.history(samples, **ref.VARIANTS[variant])
    assert got["t"].size > 40
    for key, value in got.items():
        np.testing.assert_allclose(value, d[f"{variant}/{key}"], rtol=1e-12, atol=1e-12, err_msg=f"{variant}/{key}")


def test_reference_flight_exercises_delayed_gps_and_every_source(reference):
    d, samples = reference
    names = {type(s).__name__ for s in samples}
    assert names == {"ImuSample", "MagSample", "GpsSample", "BaroSample", "FlowSample", "RangeSample"}
    replayed, resets, refused = d["srcdkf/counts"]
    assert replayed > 1000 and resets == 0 and refused == 0
