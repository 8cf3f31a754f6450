"""Estimator health: flags, test ratios and the ESTIMATOR_STATUS summary (docs/estimator.md 4).

Reported ratios are PX4's square-root form sqrt(nu^2 / (gate^2 S)), largest
component for vectors: < 0.5 normal, 0.5-1 amber, > 1 rejected.
The per-source values are named for MAVLink NAMED_VALUE_FLOAT (<= 10 chars):
``<src>_tr`` (ratio), ``<src>_inn`` (innovation of the worst component),
``<src>_ivar`` (its innovation variance), src in ``SOURCES``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_sim.nav.aiding.common import AidStatus

# ESTIMATOR_STATUS_FLAGS (MAVLink).
FLAG_ATTITUDE = 1
FLAG_VELOCITY_HORIZ = 2
FLAG_VELOCITY_VERT = 4
FLAG_POS_HORIZ_REL = 8
FLAG_POS_HORIZ_ABS = 16
FLAG_POS_VERT_ABS = 32
FLAG_POS_VERT_AGL = 64
FLAG_CONST_POS_MODE = 128
FLAG_PRED_POS_HORIZ_REL = 256
FLAG_PRED_POS_HORIZ_ABS = 512
FLAG_GPS_GLITCH = 1024
FLAG_ACCEL_ERROR = 2048

# filter_fault_flags bits (ours).
FAULT_NONFINITE_RESET = 1
FAULT_BIAS_LIMIT = 2
FAULT_VARIANCE = 4

#: Aiding sources with NAMED_VALUE_FLOAT values, in a fixed order.
SOURCES = ("gps_p", "gps_v", "mag", "baro", "flow", "acc", "hagl")


@dataclass(frozen=True, slots=True)
class SourceHealth:
    """One source's latest test ratio (sqrt form), worst innovation and its variance."""

    test_ratio: float
    innovation: float
    innovation_var: float


@dataclass(frozen=True, slots=True)
class EstimatorHealth:
    """The ESTIMATOR_STATUS-shaped summary plus per-source values.

    Attributes:
        t_s: time, s. flags: ESTIMATOR_STATUS_FLAGS bitmask.
        vel_ratio, pos_horiz_ratio, pos_vert_ratio, mag_ratio, hagl_ratio, tas_ratio:
            sqrt test ratios (ESTIMATOR_STATUS fields).
        pos_horiz_accuracy, pos_vert_accuracy: 1-sigma, m.
        filter_fault_flags: ``FAULT_*`` bitmask. resets: divergence resets so far.
        refused_samples: samples refused at the door so far.
        sources: per-source values, keys ``SOURCES``.
    """

    t_s: float
    flags: int
    vel_ratio: float
    pos_horiz_ratio: float
    pos_vert_ratio: float
    mag_ratio: float
    hagl_ratio: float
    tas_ratio: float
    pos_horiz_accuracy: float
    pos_vert_accuracy: float
    filter_fault_flags: int
    resets: int
    refused_samples: int
    sources: dict[str, SourceHealth]

    def named_values(self) -> dict[str, float]:
        """The NAMED_VALUE_FLOAT set: ``<src>_tr``, ``<src>_inn``, ``<src>_ivar`` per source."""
        out: dict[str, float] = {}
        for name in SOURCES:
            s = self.sources[name]
            out[f"{name}_tr"] = s.test_ratio
            out[f"{name}_inn"] = s.innovation
            out[f"{name}_ivar"] = s.innovation_var
        return out

    def grade(self, amber: float = 0.5, red: float = 1.0) -> str:
        """'green', 'amber' or 'red' (4.7)."""
        worst = max(s.test_ratio for s in self.sources.values())
        required = FLAG_ATTITUDE | FLAG_VELOCITY_HORIZ | FLAG_POS_HORIZ_ABS
        if worst >= red or self.filter_fault_flags or self.flags & (FLAG_GPS_GLITCH | FLAG_ACCEL_ERROR):
            return "red"
        if self.flags & required != required:
            return "red"
        return "amber" if worst >= amber else "green"


def source_health(s: AidStatus, components: slice | None = None) -> SourceHealth:
    """Summarise a status, optionally over some of its components."""
    part = slice(None) if components is None else components
    tr = s.test_ratio.tolist()[part]
    if not tr or not all(map(math.isfinite, tr)):
        return SourceHealth(0.0, 0.0, 0.0)
    k = tr.index(max(tr))  # the first largest, as np.argmax
    first = part.start or 0
    return SourceHealth(math.sqrt(tr[k]), float(s.innovation[first + k]), float(s.innovation_var[first + k]))


def summarise(
    t_s: float, flags: int, statuses: dict[str, AidStatus], P_pos: np.ndarray, fault_flags: int,
    resets: int, refused: int,
) -> EstimatorHealth:
    """Build the summary from the aid statuses and the position covariance (3, 3)."""
    src = {
        "gps_p": source_health(statuses["gps_p"]),
        "gps_v": source_health(statuses["gps_v"]),
        "mag": source_health(statuses["mag"]),
        "baro": source_health(statuses["baro"]),
        "flow": source_health(statuses["flow"]),
        "acc": source_health(statuses["accel"]),
        "hagl": source_health(statuses["hagl"]),
    }
    gps_h = source_health(statuses["gps_p"], slice(0, 2)).test_ratio
    gps_v = source_health(statuses["gps_p"], slice(2, 3)).test_ratio
    return EstimatorHealth(
        t_s=t_s,
        flags=flags,
        vel_ratio=max(src["gps_v"].test_ratio, src["flow"].test_ratio),
        pos_horiz_ratio=gps_h,
        pos_vert_ratio=max(gps_v, src["baro"].test_ratio),
        mag_ratio=src["mag"].test_ratio,
        hagl_ratio=src["hagl"].test_ratio,
        tas_ratio=0.0,
        pos_horiz_accuracy=math.sqrt(max(float(P_pos[0, 0]), float(P_pos[1, 1]))),
        pos_vert_accuracy=math.sqrt(float(P_pos[2, 2])),
        filter_fault_flags=fault_flags,
        resets=resets,
        refused_samples=refused,
        sources=src,
    )


def status_flags(
    t_s: float, statuses: dict[str, AidStatus], fault_flags: int, agl_measuring: bool, no_aid_timeout_s: float,
    valid_timeout_s: float,
) -> int:
    """The ESTIMATOR_STATUS_FLAGS of an aligned estimator, from how long ago each source fused.

    Args:
        t_s: now, s. statuses: the aid table. fault_flags: ``FAULT_*``.
        agl_measuring: a valid range within the no-aid timeout.
        no_aid_timeout_s, valid_timeout_s: the ``NavConfig`` timeouts.
    """
    age = {name: t_s - a.t_last_fuse_s for name, a in statuses.items()}
    no_aid, valid = no_aid_timeout_s, valid_timeout_s
    fl = FLAG_ATTITUDE if not (fault_flags & FAULT_NONFINITE_RESET) else 0
    if min(age["gps_v"], age["flow"]) <= no_aid:
        fl |= FLAG_VELOCITY_HORIZ
    if min(age["gps_v"], age["baro"]) <= no_aid:
        fl |= FLAG_VELOCITY_VERT
    if age["flow"] <= no_aid:
        fl |= FLAG_POS_HORIZ_REL | FLAG_PRED_POS_HORIZ_REL
    if age["gps_p"] <= valid:
        fl |= FLAG_POS_HORIZ_ABS | FLAG_PRED_POS_HORIZ_ABS
    if min(age["gps_p"], age["baro"]) <= valid:
        fl |= FLAG_POS_VERT_ABS
    if agl_measuring:
        fl |= FLAG_POS_VERT_AGL
    if min(age["gps_p"], age["gps_v"], age["flow"]) > no_aid:
        fl |= FLAG_CONST_POS_MODE
    if statuses["gps_p"].rejected:
        fl |= FLAG_GPS_GLITCH
    if fault_flags & FAULT_BIAS_LIMIT:
        fl |= FLAG_ACCEL_ERROR
    return fl
