"""What the companion says about its link and its filter: message rates, drops, events, the estimate."""

from __future__ import annotations

import math

from vehicle_sim.companion.convert import CONVERSIONS


def describe(pipeline, duration_s: float, events: bool = True) -> list[str]:
    """Lines for the terminal: what arrived at what rate, what was dropped, what happened, where we are."""
    p = pipeline
    rates = p.rates_hz(duration_s)
    used = [f"{k} {hz:.1f} Hz" for k, hz in rates.items() if k in CONVERSIONS]
    lines = ["sensors: " + (", ".join(used) if used else "none (no sensor message arrived)")]
    other = [f"{k} {hz:.1f} Hz" for k, hz in rates.items() if k not in CONVERSIONS]
    if other:
        lines.append("other: " + ", ".join(other))
    r = p.imu_rate
    if r.rate_hz is not None:
        lines.append(f"imu: {r.rate_hz:.0f} Hz of new samples ({r.asked_hz:.0f} Hz asked),"
                     f" longest interval {r.longest_s * 1e3:.0f} ms")
    if p.dropped:
        lines.append("dropped (duplicate, late or reordered): "
                     + ", ".join(f"{k} {n}" for k, n in sorted(p.dropped.items())))
    if p.est is not None and p.est.refused:
        lines.append("refused by the filter: " + ", ".join(f"{k} {n}" for k, n in sorted(p.est.refused.items())))
    if events:
        lines += [f"[{e.t_s:8.2f} s] {e.text}" for e in p.events]
    lines.append(f"profile: {p.profile_name or 'not chosen yet'}; restarts: {p.restarts};"
                 f" IMU samples filtered: {p.imu_samples}")
    if p.aligned:
        s = p.est.solution()
        offset = p.position_offset_m()
        pos = s.pos_ned_m if offset is None else s.pos_ned_m + offset
        frame = "the autopilot's origin" if offset is not None else "the filter's own origin"
        lines.append(f"estimate at {p.t_s:.2f} s: NED {pos[0]:.2f} {pos[1]:.2f} {pos[2]:.2f} m about {frame},"
                     f" accuracy {s.pos_horiz_accuracy_m:.2f} m horizontal"
                     + ("" if math.isfinite(s.pos_horiz_accuracy_m) else " (no position aiding)"))
    return lines
