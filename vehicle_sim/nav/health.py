"""Estimator health: flags, test ratios and the ESTIMATOR_STATUS summary (docs/estimator.md 4).

One record, `EstimatorHealth`, from the filter to the wire: the vehicle's telemetry and
the companion put it on MAVLink with `vehicle_sim.mavlink.health_wire`, the ground
station decodes it by the same names. Reported ratios are PX4's square-root form
sqrt(nu^2 / (gate^2 S)), largest component for vectors: < 0.5 normal, 0.5-1 amber,
> 1 rejected (the ground station grades them). Per source (``SOURCES``, the keys of
the estimator's aid table) the NAMED_VALUE_FLOAT names (<= 10 chars) are
``<src>_tr`` (ratio), ``<src>_inn`` (innovation of the worst component) and
``<src>_ivar`` (its innovation variance).

The flag bits are MAVLink's ESTIMATOR_STATUS_FLAGS, read from the pymavlink dialect
(the estimator's verdict is defined in those terms, as PX4's is), not typed here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as _dialect

from vehicle_sim.nav.aiding.common import AidStatus

# ESTIMATOR_STATUS_FLAGS, from the dialect.
FLAG_ATTITUDE = _dialect.ESTIMATOR_ATTITUDE
FLAG_VELOCITY_HORIZ = _dialect.ESTIMATOR_VELOCITY_HORIZ
FLAG_VELOCITY_VERT = _dialect.ESTIMATOR_VELOCITY_VERT
FLAG_POS_HORIZ_REL = _dialect.ESTIMATOR_POS_HORIZ_REL
FLAG_POS_HORIZ_ABS = _dialect.ESTIMATOR_POS_HORIZ_ABS
FLAG_POS_VERT_ABS = _dialect.ESTIMATOR_POS_VERT_ABS
FLAG_POS_VERT_AGL = _dialect.ESTIMATOR_POS_VERT_AGL
FLAG_CONST_POS_MODE = _dialect.ESTIMATOR_CONST_POS_MODE
FLAG_PRED_POS_HORIZ_REL = _dialect.ESTIMATOR_PRED_POS_HORIZ_REL
FLAG_PRED_POS_HORIZ_ABS = _dialect.ESTIMATOR_PRED_POS_HORIZ_ABS
FLAG_GPS_GLITCH = _dialect.ESTIMATOR_GPS_GLITCH
FLAG_ACCEL_ERROR = _dialect.ESTIMATOR_ACCEL_ERROR

# filter_fault_flags bits (ours).
FAULT_NONFINITE_RESET = 1
FAULT_BIAS_LIMIT = 2
FAULT_VARIANCE = 4

#: Aiding sources with NAMED_VALUE_FLOAT values, in a fixed order: the aid table's keys.
SOURCES = ("gps_p", "gps_v", "mag", "baro", "flow", "accel", "hagl")
#: NAMED_VALUE_FLOAT suffixes: test ratio, innovation, innovation variance.
SUFFIXES = ("tr", "inn", "ivar")


@dataclass(frozen=True, slots=True)
class SourceHealth:
    """One source's latest test ratio (sqrt form), worst innovation and its variance (measurement units)."""

    test_ratio: float
    innovation: float
    innovation_var: float


_NO_SOURCE = SourceHealth(0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class EstimatorHealth:
    """The ESTIMATOR_STATUS-shaped summary plus per-source values.

    Attributes:
        t_s: time, s. flags: ESTIMATOR_STATUS_FLAGS bitmask.
        vel_ratio, pos_horiz_ratio, pos_vert_ratio, mag_ratio, hagl_ratio, tas_ratio:
            sqrt test ratios (ESTIMATOR_STATUS fields).
        pos_horiz_accuracy_m, pos_vert_accuracy_m: 1-sigma position accuracy, m.
        filter_fault_flags: ``FAULT_*`` bitmask. resets: divergence resets so far.
        refused_samples: samples refused at the door so far.
        sources: per-source values, keys ``SOURCES`` in that order (none without a filter).
    """

    t_s: float
    flags: int
    vel_ratio: float
    pos_horiz_ratio: float
    pos_vert_ratio: float
    mag_ratio: float
    hagl_ratio: float
    tas_ratio: float
    pos_horiz_accuracy_m: float
    pos_vert_accuracy_m: float
    filter_fault_flags: int
    resets: int
    refused_samples: int
    sources: dict[str, SourceHealth]

    def named_values(self) -> dict[str, float]:
        """The NAMED_VALUE_FLOAT set: ``<src>_tr``, ``<src>_inn``, ``<src>_ivar`` per source."""
        out: dict[str, float] = {}
        for name, s in self.sources.items():
            out[f"{name}_tr"] = s.test_ratio
            out[f"{name}_inn"] = s.innovation
            out[f"{name}_ivar"] = s.innovation_var
        return out


def without_filter(t_s: float, pos_horiz_accuracy_m: float, pos_vert_accuracy_m: float) -> EstimatorHealth:
    """The summary of a navigation source with no filter behind it (no flags, no ratios, no sources)."""
    return EstimatorHealth(t_s, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, pos_horiz_accuracy_m, pos_vert_accuracy_m, 0, 0, 0, {})


def source_health(s: AidStatus, components: slice | None = None) -> SourceHealth:
    """Summarise a status, optionally over some of its components."""
    part = slice(None) if components is None else components
    tr = s.test_ratio.tolist()[part]
    if not tr or not all(map(math.isfinite, tr)):
        return _NO_SOURCE
    k = tr.index(max(tr))  # the first largest, as np.argmax
    first = part.start or 0
    return SourceHealth(math.sqrt(tr[k]), float(s.innovation[first + k]), float(s.innovation_var[first + k]))


def summarise(
    t_s: float, flags: int, statuses: dict[str, AidStatus], P_pos: np.ndarray, fault_flags: int,
    resets: int, refused: int,
) -> EstimatorHealth:
    """Build the summary from the aid statuses and the position covariance (3, 3)."""
    src = {name: source_health(statuses[name]) for name in SOURCES}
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
        pos_horiz_accuracy_m=math.sqrt(max(float(P_pos[0, 0]), float(P_pos[1, 1]))),
        pos_vert_accuracy_m=math.sqrt(float(P_pos[2, 2])),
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
