"""Autopilot messages in, the navigation estimate out: the one pipeline live and on a tlog.

`Pipeline.handle(msg, now_s)` takes every message the autopilot sends. Sensor
messages go through `convert.Converter` into the same `vehicle_sim.nav`
estimator the simulated flight computer and `vehicle-sim replay` run (its
public API only); the autopilot's own estimate and origin go to
`reference.AutopilotView`. Everything runs on the autopilot's clock, so the
result depends only on the messages, never on when they arrived: the tlog
replay is bit-identical run after run.

What goes wrong on a link is handled here, and said in `events`:

- a message of a type no newer than the last of that type (duplicated, late,
  reordered) is dropped and counted, so the filter never propagates twice;
- the autopilot's clock going back (`clock.RebootDetector`) or the IMU silent
  for `RESTART_AFTER_GAP_S` restarts the filter from scratch;
- GPS fixes stopping for `GPS_LOST_S`, and coming back;
- an IMU stream sparser than the companion asks for (`imu_rate.ImuRate`).

``--profile auto`` picks its noise profile from the first `AUTO_WINDOW_S` of
IMU data (`nav.profile.choose`); samples wait in a bounded buffer until then.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from vehicle_sim.companion.clock import RebootDetector
from vehicle_sim.companion.convert import CONVERSIONS, Converter, message_time_s
from vehicle_sim.companion.imu_rate import ImuRate
from vehicle_sim.companion.link import STREAMS
from vehicle_sim.companion.reference import ESTIMATE_TYPES, ORIGIN_TYPES, AutopilotView
from vehicle_sim.nav import profile as nav_profile
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.replay.logdata import DEFAULT_GPS_DELAY_S, RESTART_AFTER_GAP_S
from vehicle_sim.samples import GpsSample, ImuSample

#: IMU time the ``auto`` profile measures the vibration over before the filter starts, s.
AUTO_WINDOW_S = 2.0
_AUTO_MAX_SAMPLES = 4000
#: No new GPS fix for this long is said as a lost GPS, s.
GPS_LOST_S = 2.0
#: Events kept for the report (the oldest are dropped beyond it).
MAX_EVENTS = 200


@dataclass(frozen=True, slots=True)
class Event:
    """Something the user should know: when (autopilot clock, s) and what."""

    t_s: float
    text: str


class Pipeline:
    """The companion's navigation.

    Args:
        kind: "srcdkf" or "ekf".
        profile: ``sim``, ``real``, ``auto`` or a profile file.
        gps_delay_s: the receiver latency GPS_RAW_INT times are corrected by.
        on_imu: called after every IMU sample the filter took (the CSV log).

    Raises:
        nav.profile.ProfileError: a profile that cannot be used.
    """

    def __init__(self, kind: str = "srcdkf", profile: str = "auto", gps_delay_s: float = DEFAULT_GPS_DELAY_S,
                 on_imu: Callable[[Pipeline], None] | None = None) -> None:
        self.kind = kind
        self.requested_profile = profile
        self._fixed = None if profile == "auto" else nav_profile.load(profile)
        self.profile_name = None if self._fixed is None else self._fixed.name
        self.config: NavConfig | None = None if self._fixed is None else self._fixed.config()
        self.on_imu = on_imu
        self.conv = Converter(gps_delay_s)
        self.reboots = RebootDetector()
        self.ap = AutopilotView()
        self.est: Estimator | None = None if self.config is None else Estimator(kind, config=self.config)
        self._pending: list = []  # samples waiting for the auto profile
        self._last_t: dict[str, float] = {}
        self._last_imu_t: float | None = None
        self.imu_rate = ImuRate(STREAMS["HIGHRES_IMU"])
        self._last_fix_t: float | None = None
        self._gps_lost = False
        self.t_s = 0.0  # the latest IMU time fed, autopilot clock
        self.restarts = 0  # the ODOMETRY reset counter
        self.received: dict[str, int] = {}
        self.dropped: dict[str, int] = {}
        self.events: list[Event] = []
        self._unsaid = 0
        self.imu_samples = 0
        self._offset_key = None
        self._offset_m = None

    # ------------------------------------------------------------------ input
    def handle(self, msg) -> None:
        """Take one message from the autopilot."""
        mtype = msg.get_type()
        self.received[mtype] = self.received.get(mtype, 0) + 1
        conversion = CONVERSIONS.get(mtype)
        if conversion is None:
            if mtype in ORIGIN_TYPES:
                self.ap.handle(mtype, msg)
            elif mtype in ESTIMATE_TYPES and (t_s := message_time_s(msg)) is not None and self._fresh(mtype, t_s):
                self.ap.handle(mtype, msg)
            return
        method, field, scale = conversion
        t_s = getattr(msg, field) * scale
        if not self._fresh(mtype, t_s):
            return
        is_imu = mtype in ("HIGHRES_IMU", "SCALED_IMU", "RAW_IMU")
        if is_imu and self._last_imu_t is not None and t_s - self._last_imu_t > RESTART_AFTER_GAP_S:
            self._restart(t_s, f"IMU silent for {t_s - self._last_imu_t:.1f} s: filter restarted")
        if is_imu:
            self._last_imu_t = t_s
            if (said := self.imu_rate.observe(t_s)) is not None:
                self._say(t_s, said)
        for sample in method(self.conv, msg, t_s):
            self._feed(sample)

    def _fresh(self, mtype: str, t_s: float) -> bool:
        """False for a duplicate / late / reordered message; restarts on a reboot."""
        if not math.isfinite(t_s):
            self.dropped[mtype] = self.dropped.get(mtype, 0) + 1
            return False
        if self.reboots.observe(t_s):
            self._restart(t_s, f"autopilot clock went back to {t_s:.1f} s (reboot): filter restarted")
            self.ap.reset()
        last = self._last_t.get(mtype)
        if last is not None and t_s <= last:
            self.dropped[mtype] = self.dropped.get(mtype, 0) + 1
            return False
        self._last_t[mtype] = t_s
        return True

    def _feed(self, sample) -> None:
        if isinstance(sample, GpsSample):
            if self._gps_lost:
                self._say(sample.t_s, f"gps: fixes again after {sample.t_s - self._last_fix_t:.1f} s")
                self._gps_lost = False
            self._last_fix_t = sample.t_s
        if self.est is None:
            self._pending.append(sample)
            imu = [s for s in self._pending if type(s) is ImuSample]
            if imu and (imu[-1].t_s - imu[0].t_s >= AUTO_WINDOW_S or len(self._pending) >= _AUTO_MAX_SAMPLES):
                self._start_auto(imu)
            return
        self.est.handle(sample)
        if type(sample) is ImuSample:
            self.t_s = sample.t_s
            self.imu_samples += 1
            if (not self._gps_lost and self._last_fix_t is not None
                    and sample.t_s - self._last_fix_t > GPS_LOST_S):
                self._gps_lost = True
                self._say(sample.t_s, f"gps: no fix for {GPS_LOST_S:.0f} s")
            if self.on_imu is not None:
                self.on_imu(self)

    def _start_auto(self, imu: list) -> None:
        import numpy as np

        accel = np.array([s.accel_mps2 for s in imu])
        dt = float(np.median([s.dt_s for s in imu]))
        name, reason = nav_profile.choose(nav_profile.vibration_mps2_rthz(accel, dt))
        self.profile_name = name
        self.config = nav_profile.load(name).config()
        self._say(imu[-1].t_s, f"profile: {name} ({reason})")
        self.est = Estimator(self.kind, config=self.config)
        pending, self._pending = self._pending, []
        for s in pending:
            self._feed(s)

    def _restart(self, t_s: float, why: str) -> None:
        self._say(t_s, why)
        self.restarts += 1
        self.conv.reset()
        self._last_t.clear()
        self._last_imu_t = None
        self.imu_rate.reset()
        self._last_fix_t, self._gps_lost = None, False
        self._pending = []
        self.est = None if self.config is None else Estimator(self.kind, config=self.config)

    def _say(self, t_s: float, text: str) -> None:
        self.events.append(Event(t_s, text))
        self._unsaid = min(self._unsaid + 1, MAX_EVENTS)
        del self.events[:-MAX_EVENTS]

    def new_events(self) -> list[Event]:
        """Events since the last call (for a live display)."""
        n, self._unsaid = self._unsaid, 0
        return self.events[len(self.events) - n:] if n else []

    # ------------------------------------------------------------------ output
    @property
    def aligned(self) -> bool:
        """True once the filter has an estimate."""
        return self.est is not None and self.est.aligned

    def rates_hz(self, duration_s: float) -> dict[str, float]:
        """Messages received per type over `duration_s`, Hz."""
        if duration_s <= 0.0:
            return {}
        return {k: n / duration_s for k, n in sorted(self.received.items())}

    def position_offset_m(self):
        """Where the filter's NED origin lies in the autopilot's local frame, m (3,); None without both origins."""
        own, theirs = (self.est.origin if self.est is not None else None), self.ap.origin
        if own is None or theirs is None:
            return None
        key = (own, theirs)
        if key != self._offset_key:
            from vehicle_sim import geodesy

            self._offset_key = key
            self._offset_m = geodesy.geodetic_to_ned(own.lat_deg, own.lon_deg, own.alt_amsl_m, theirs)
        return self._offset_m


def warm_up(kind: str = "srcdkf", seconds: float = 12.0) -> None:
    """Call the filter's kernels once on a vehicle at rest, so none compiles while a link waits.

    numba loads (or, on a fresh install, compiles) each kernel on its first
    call, seconds during which a live loop would read nothing and the
    autopilot's streams would overflow the socket.
    """
    import numpy as np

    from vehicle_sim import geodesy
    from vehicle_sim.samples import BaroSample, FlowSample, MagSample, RangeSample

    home = geodesy.Home()
    field = np.array(geodesy.home_magnetic_field(home).field_ned_gauss)
    est = Estimator(kind, config=nav_profile.load("sim").config())
    rng = np.random.default_rng(0)
    still = np.array([0.0, 0.0, -9.80665])
    for k in range(1, int(seconds / 0.004)):
        t = k * 0.004
        est.handle(ImuSample(t, 0.004, rng.normal(0, 1e-3, 3), still + rng.normal(0, 0.02, 3)))
        if k % 5 == 0:
            est.handle(MagSample(t, field + rng.normal(0, 1e-3, 3)))
            est.handle(BaroSample(t, home.alt_amsl_m + rng.normal(0, 0.1), 101325.0))
            est.handle(FlowSample(t, 0.02, rng.normal(0, 1e-3, 2), np.zeros(3), 255, -1.0))
            est.handle(RangeSample(t, 0.1 + rng.normal(0, 0.01), 0.05, 8.0, True))
        if k % 50 == 0:
            est.handle(GpsSample(t, t - 0.11, home.lat_deg, home.lon_deg, home.alt_amsl_m, np.zeros(3), 3, 12,
                                 0.8, 1.2, 0.2))
