"""Range finder: the ground under the vehicle, and the range checked against the height (monitor only).

The ground's down position is a one-state random walk (``hagl_ground_rw_m_rthz``,
PX4's terrain estimate) updated by every range that passes the gate, so a slow
drift of the frame's vertical datum is absorbed and a range glitch or a step in
the ground stands out; a step that stays is accepted once the ground's variance
has grown to cover it. The ``hagl`` status is not fused into the filter; the
latest range also serves a flow sensor that measures none.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding.common import AidingSource, AidStatus
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import quat_to_euler
from vehicle_sim.samples import RangeSample


class RangeAiding(AidingSource):
    """The range finder's ground estimate and its ``hagl`` status."""

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("hagl", board, cfg)
        self.last: RangeSample | None = None
        self.ground_down_m = float("nan")  # the ground under the range finder, nav-frame down, m
        self._ground_var_m2 = 0.0
        self._t_ground_s = 0.0

    def valid_since(self, t_s: float, max_age_s: float) -> float:
        """The latest valid range, m, if it is at most ``max_age_s`` old at ``t_s``; else NaN."""
        r = self.last
        ok = r is not None and r.valid and t_s - r.t_s <= max_age_s
        return r.distance_m if ok else float("nan")

    def measuring(self, t_s: float, timeout_s: float) -> bool:
        """A valid range within the last ``timeout_s`` (the AGL flag)."""
        return self.last is not None and self.last.valid and t_s - self.last.t_s < timeout_s

    def on_range(self, filt, s: RangeSample) -> None:
        """Check one range against the height above the tracked ground."""
        self.last = s
        if filt is None or not s.valid:
            return
        roll, pitch, _ = quat_to_euler(filt.x[st.QUAT])
        cos_tilt = max(math.cos(roll) * math.cos(pitch), 0.3)
        down = float(filt.x[st.I_POS + 2])
        c = self.cfg
        sig = c.range_noise_m + c.range_noise_frac * s.distance_m
        if not math.isfinite(self.ground_down_m):
            self.ground_down_m, self._ground_var_m2 = down + s.distance_m * cos_tilt, sig**2
        else:
            self._ground_var_m2 += c.hagl_ground_rw_m_rthz**2 * max(s.t_s - self._t_ground_s, 0.0)
        self._t_ground_s = s.t_s
        pred = (self.ground_down_m - down) / cos_tilt
        ivar = (float(filt.pos_variances()[2]) + self._ground_var_m2) / cos_tilt**2 + sig**2
        nu = s.distance_m - pred
        tr = np.array([nu * nu / (c.hagl_gate_sigma**2 * ivar)])
        rejected = bool(tr[0] > 1.0)
        if not rejected:  # scalar Kalman update of the ground, measured through H = 1/cos_tilt
            k = self._ground_var_m2 / cos_tilt / ivar
            self.ground_down_m += k * nu
            self._ground_var_m2 *= 1.0 - k / cos_tilt
        self.status = AidStatus(np.array([s.distance_m]), np.array([sig**2]), np.array([nu]),
                                np.array([ivar]), tr, False, rejected, s.t_s,
                                "hagl: range checked against height (monitor only)")

    def on_height_reset(self, delta_down_m: float) -> None:
        """The estimate's height was reset: the ground, measured from it, moves with it."""
        if math.isfinite(self.ground_down_m):
            self.ground_down_m += delta_down_m
