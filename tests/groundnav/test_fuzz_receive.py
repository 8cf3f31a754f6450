"""groundnav's receive path under hostile input: parser, telemetry model, snapshot, health.

Whatever arrives, nothing raises, unknown values stay None (never NaN or inf) and the
model's memory stays bounded (issue 21, "Suites").
"""

from __future__ import annotations

import dataclasses
import math
import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groundnav.config import HealthConfig
from groundnav.link import messages as mav
from groundnav.model.health import grade_vehicle
from groundnav.model.telemetry import TelemetryStore
from tests.fuzz_frames import message, random_datagrams, random_valid_frames

#: Every message type the telemetry model decodes.
HANDLED = ("HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "STATUSTEXT",
           "NAMED_VALUE_FLOAT", "ESTIMATOR_STATUS", "VIBRATION", "MISSION_ITEM_REACHED", "SYS_STATUS",
           "GPS_RAW_INT", "HOME_POSITION", "EXTENDED_SYS_STATE", "BATTERY_STATUS", "MISSION_CURRENT")  # fmt: skip


def _non_finite(value, path="snapshot"):
    """Paths of NaN/inf floats anywhere in a snapshot."""
    if isinstance(value, float):
        return [] if math.isfinite(value) else [path]
    if dataclasses.is_dataclass(value):
        return [p for f in dataclasses.fields(value) for p in _non_finite(getattr(value, f.name), f"{path}.{f.name}")]
    if isinstance(value, (tuple, list)):
        return [p for i, v in enumerate(value) for p in _non_finite(v, f"{path}[{i}]")]
    if isinstance(value, dict) or hasattr(value, "items"):
        return [p for k, v in value.items() for p in _non_finite(v, f"{path}[{k!r}]")]
    return []


def _check_every_vehicle(store: TelemetryStore, now_s: float) -> int:
    seen = 0
    for sysid in range(256):
        snap = store.snapshot(sysid, now_s)
        if snap is None:
            continue
        seen += 1
        assert _non_finite(snap) == []
        grade_vehicle(snap, HealthConfig())
    return seen


def test_ten_thousand_random_datagrams():
    parser, store = mav.Parser(), TelemetryStore()
    for i, data in enumerate(random_datagrams(random.Random(11), 10_000)):
        for msg in parser.feed(data):
            store.ingest(msg, i * 1e-3)
        parser.end_datagram()
    assert parser.bad_frames > 1000
    _check_every_vehicle(store, 10.0)


def test_ten_thousand_valid_frames_of_every_type_with_random_payloads():
    parser, store = mav.Parser(), TelemetryStore()
    decoded = set()
    frames = random_valid_frames(random.Random(12), 10_000, sysids=(1, 2, 42, 255))
    for i, data in enumerate(frames):
        for msg in parser.feed(data):
            decoded.add(msg.get_type())
            store.ingest(msg, i * 1e-3)
        parser.end_datagram()
    assert len(decoded) > 150 and set(HANDLED) <= decoded
    assert _check_every_vehicle(store, 10.0) == 4
    for sysid in (1, 2, 42, 255):  # bounded: one pending STATUSTEXT set and ring buffers per vehicle
        vehicle = store._vehicles[sysid]
        assert len(vehicle.chunks) <= 4 and all(len(h) <= store.config.history_len for h in vehicle.history.values())


_any_handled = st.one_of([message(name) for name in HANDLED])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(msgs=st.lists(_any_handled, min_size=1, max_size=8))
def test_hypothesis_fields_of_every_decoded_type_never_raise_or_leak_nan(msgs):
    encoder, parser, store = mav.Encoder(1, 1), mav.Parser(), TelemetryStore()
    heartbeat = mav.make("HEARTBEAT", type=2, autopilot=12, base_mode=129, custom_mode=4 << 16 | 4 << 24,
                         system_status=4, mavlink_version=3)  # fmt: skip
    for t_s, msg in enumerate([heartbeat, *msgs]):
        for decoded in parser.feed(encoder.encode(msg)):
            store.ingest(decoded, float(t_s))
    assert _check_every_vehicle(store, 10.0) == 1
