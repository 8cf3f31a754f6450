"""The estimator health record on the wire: the vehicle's names are the ones groundnav decodes.

groundnav never imports vehicle_sim at run time, so the NAMED_VALUE_FLOAT names and the
ESTIMATOR_STATUS fields are the contract between them; this test holds both sides to it.
"""

from __future__ import annotations

import pytest

from groundnav.config import HealthConfig
from groundnav.model import health as gcs_health
from groundnav.model.telemetry import TelemetryStore
from vehicle_sim.mavlink import health_wire
from vehicle_sim.mavlink.wire import Decoder, Encoder
from vehicle_sim.nav import health


def _record() -> health.EstimatorHealth:
    """A summary whose every source says something different (ratio 0.1 * (i + 1))."""
    sources = {name: health.SourceHealth(0.1 * (i + 1), 0.01 * (i + 1), 0.5 + i) for i, name in enumerate(health.SOURCES)}
    return health.EstimatorHealth(12.0, 831, 0.2, 0.3, 0.4, 0.1, 0.2, 0.0, 0.45, 0.85, 0, 0, 0, sources)


def _received(h: health.EstimatorHealth):
    """What groundnav's model decodes from the frames the vehicle sends for `h`."""
    enc, dec = Encoder(1, 1), Decoder()
    frames = [health_wire.estimator_status(h, 12_000_000), *health_wire.named_value_floats(h, 12_000)]
    store = TelemetryStore()
    for msg in frames:
        for got in dec.decode_datagram(enc.pack(msg)):
            store.ingest(got, 1.0)
    return store.snapshot(1, 1.0)


def test_every_source_the_vehicle_sends_is_one_groundnav_knows_by_name():
    assert set(health.SOURCES) <= set(gcs_health.SOURCE_LABELS)
    assert tuple("_" + s for s in health.SUFFIXES) == gcs_health.NAMED_SUFFIXES
    names = health_wire.named_value_floats(_record(), 0)
    assert all(len(m.name) <= 10 for m in names)


def test_groundnav_decodes_and_grades_every_value_the_vehicle_puts_on_the_wire():
    h = _record()
    snap = _received(h)
    assert snap.estimator.flags == h.flags
    assert snap.estimator.pos_horiz_accuracy_m == pytest.approx(h.pos_horiz_accuracy_m)
    assert snap.estimator.pos_vert_accuracy_m == pytest.approx(h.pos_vert_accuracy_m)
    assert snap.estimator.ratios["hagl_ratio"] == pytest.approx(h.hagl_ratio)
    for name, value in h.named_values().items():
        assert snap.named_values[name] == pytest.approx(value)
    report = gcs_health.grade_estimator(snap.estimator, snap.named_values, snap.t_s, 3, HealthConfig())
    rows = {row.label: row for row in gcs_health.source_ratios(report.ratios)}
    for name in health.SOURCES:
        label = gcs_health.SOURCE_LABELS[name]
        assert (f"{name}_tr", pytest.approx(h.sources[name].test_ratio)) in rows[label].raw
    # flow (0.5), accel (0.6) and hagl (0.7; its ESTIMATOR_STATUS hagl_ratio 0.2 is the better) are amber
    assert sorted(f.source for f in report.findings) == ["accel_tr", "flow_tr", "hagl_tr"]


def test_groundnav_still_reads_the_accelerometer_by_its_old_wire_name():
    assert gcs_health.ratio_label("acc_tr") == gcs_health.ratio_label("accel_tr") == "Accelerometer tilt"
