"""State buffer for delayed GPS: fuse at the PPS time, then re-propagate (docs/estimator.md 3.3).

One slot per IMU window holds (t, IMU inputs, the state right after that time
update, and the measurement updates fused on top of it, as callables). A fix
valid at ``t_pps`` restores the newest slot at or before it, re-applies that
slot's updates, fuses the fix, then replays every later IMU window *and every
later mag/baro/flow/accel update* in order, so no in-window information is lost.
The fix itself joins the slot's updates, so a later, older-stamped fix replays it.
A replay may integrate several windows in one time update and leave the
windows inside such a merge without a snapshot (``snap is None``); a later fix
valid at one of them restores the newest earlier snapshot and replays forward.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import merge_windows


@dataclass(slots=True)
class Slot:
    """One IMU window in the buffer (mutable: replays refresh ``snap``, None inside a merge)."""

    t_s: float
    gyro_rad_s: np.ndarray
    accel_mps2: np.ndarray
    dt_s: float
    snap: tuple | None
    accel_noise: np.ndarray | None = None  # an impact window's inflated accel noise (replayed alone)
    events: list[Callable[[], None]] = field(default_factory=list)


class DelayBuffer:
    """Fixed-lag ring buffer of filter snapshots.

    Args:
        slots: capacity in IMU windows (128 = 0.5 s at 250 Hz).
    """

    def __init__(self, slots: int) -> None:
        self._slots: deque[Slot] = deque(maxlen=slots)

    def __len__(self) -> int:
        return len(self._slots)

    def clear(self) -> None:
        """Forget everything (after a reset)."""
        self._slots.clear()

    def push(self, t_s: float, gyro_rad_s: np.ndarray, accel_mps2: np.ndarray, dt_s: float, snap: tuple,
             accel_noise: np.ndarray | None = None) -> None:
        """Record the state right after the time update of one IMU window (its inputs as used)."""
        self._slots.append(Slot(t_s, gyro_rad_s, accel_mps2, dt_s, snap, accel_noise))

    def attach(self, event: Callable[[], None]) -> None:
        """Remember a measurement update just applied at the newest slot, for replays."""
        if self._slots:
            self._slots[-1].events.append(event)

    def fuse_delayed(
        self,
        t_pps_s: float,
        restore: Callable[[tuple], None],
        propagate: Callable[[list[Slot]], None],
        fuse: Callable[[], None],
    ) -> int:
        """Fuse a measurement valid at ``t_pps_s`` and re-propagate to now.

        Args:
            t_pps_s: time of validity, s.
            restore: puts the filter at a snapshot.
            propagate: runs the time updates of consecutive stored windows in order,
                refreshing the last one's ``snap`` and each other one's (or setting it
                to None where it merged windows); called once per run of windows up to
                (and including) the next one with measurement updates, so a compiled
                filter can replay a whole run in one call.
            fuse: applies the delayed measurement at the restored time.

        Returns:
            The number of IMU windows replayed, or -1 when ``t_pps_s`` is older
            than the buffer's oldest snapshot (nothing done).
        """
        j = -1
        for k in range(len(self._slots) - 1, -1, -1):
            if self._slots[k].t_s <= t_pps_s:
                j = k
                break
        i = j
        while i >= 0 and self._slots[i].snap is None:
            i -= 1
        if i < 0:
            return -1
        slot = self._slots[i]
        restore(slot.snap)
        for ev in slot.events:
            ev()
        self._replay(i + 1, j + 1, propagate)
        fuse()
        self._slots[j].events.append(fuse)
        self._replay(j + 1, len(self._slots), propagate)
        return len(self._slots) - 1 - i

    def _replay(self, start: int, stop: int, propagate: Callable[[list[Slot]], None]) -> None:
        """Re-run slots[start:stop]: runs of time updates, each slot's measurement updates in order."""
        run: list[Slot] = []
        for k in range(start, stop):
            s = self._slots[k]
            run.append(s)
            if s.events:
                propagate(run)
                run = []
                for ev in s.events:
                    ev()
        if run:
            propagate(run)


def replay_windows(filt, slots: list[Slot], noise, replay_window_s: float) -> None:
    """Re-run the time updates of stored windows (one compiled call), refreshing their snapshots.

    Consecutive windows are merged into one time update of at most
    ``replay_window_s`` (``ins.merge_windows``); the slots inside a merge keep no
    snapshot. An impact window is replayed alone with its own inflated accel noise.

    Args:
        filt: the core filter (``core.FilterCore``), at the state before ``slots[0]``.
        slots: the windows to replay. noise: the ``process_noise.ProcessNoise``.
        replay_window_s: ``NavConfig.gps_replay_window_s``.
    """
    impact = np.array([s.accel_noise is not None for s in slots])
    gyro, accel, dt, ends = merge_windows(
        np.array([s.gyro_rad_s for s in slots]), np.array([s.accel_mps2 for s in slots]),
        np.array([s.dt_s for s in slots]), replay_window_s, impact)
    starts = [0, *ends.tolist()[:-1]]
    if filt.mode == st.MODE_ADDITIVE16:  # its yaw noise column follows q step by step
        snaps = []
        for c in range(len(dt)):
            sigma, Sq = noise.step(float(dt[c]), filt.x[st.QUAT])
            filt.predict(gyro[c], accel[c], float(dt[c]), _with_impact(sigma, slots[starts[c]]), Sq)
            snaps.append(filt.snapshot())
    else:
        factors = [noise.factors(d) for d in dt.tolist()]
        sigmas = [n[0] for n in factors]
        if impact.any():
            sigmas = [_with_impact(sig, slots[i]) for sig, i in zip(sigmas, starts)]
        snaps = filt.predict_run(gyro, accel, dt, np.array(sigmas), np.array([n[1] for n in factors]))
    start = 0
    for end, snap in zip(ends.tolist(), snaps):
        for slot in slots[start : end - 1]:
            slot.snap = None
        slots[end - 1].snap = snap
        start = end


def _with_impact(sigma: np.ndarray, slot: Slot) -> np.ndarray:
    """The IMU noise of a replayed window: its own inflated accel noise if it was an impact."""
    if slot.accel_noise is None:
        return sigma
    return np.concatenate([slot.accel_noise, sigma[st.NOISE_GYRO]])
