"""The estimator's health on the wire: ESTIMATOR_STATUS and the per-source NAMED_VALUE_FLOATs.

One encoder for the simulated vehicle's telemetry and the companion alike, so both
send the same names (``nav/health.py`` defines them; the ground station decodes them
by the same names, and a test holds the two sides together). Integer fields are
clamped, so no flag value can wrap or raise.
"""

from __future__ import annotations

from vehicle_sim.mavlink.wire import Message, mav
from vehicle_sim.nav.health import EstimatorHealth

#: NAMED_VALUE_FLOAT.name is char[10].
_NAME_LEN = 10


def estimator_status(h: EstimatorHealth, time_usec: int) -> Message:
    """ESTIMATOR_STATUS of the summary, stamped `time_usec` (us since boot)."""
    return mav.MAVLink_estimator_status_message(
        time_usec, min(max(int(h.flags), 0), 65535), h.vel_ratio, h.pos_horiz_ratio, h.pos_vert_ratio,
        h.mag_ratio, h.hagl_ratio, h.tas_ratio, h.pos_horiz_accuracy_m, h.pos_vert_accuracy_m,
    )  # fmt: skip


def named_value_floats(h: EstimatorHealth, time_boot_ms: int) -> list[Message]:
    """One NAMED_VALUE_FLOAT per value of `EstimatorHealth.named_values` (``<src>_tr``, ``_inn``, ``_ivar``)."""
    t_ms = time_boot_ms % (1 << 32)
    return [
        mav.MAVLink_named_value_float_message(t_ms, name.encode("ascii", "replace")[:_NAME_LEN], value)
        for name, value in h.named_values().items()
    ]
