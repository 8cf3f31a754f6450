"""Which filter configuration a log replays with (``--profile sim|real|auto|FILE``).

``sim``, ``real`` or a file: that noise profile as it is. ``auto`` (the
default): the profile the log's vibration calls for (`nav.profile.choose`);
on a real airframe the autopilot's own noise parameters, where the log has
them, then replace the profile's figures (`nav.profile.from_autopilot`), since
they are what the vehicle was tuned with. Either way the log's own facts come
last (`run.nav_config`: declination, date, GPS accuracy rule).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from vehicle_sim.nav import profile as nav_profile
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.replay.logdata import LogData
from vehicle_sim.replay.run import nav_config
from vehicle_sim.samples import ImuSample

PROFILE_CHOICES = ("sim", "real", "auto")


@dataclass(frozen=True, slots=True)
class Tuning:
    """The configuration a replay runs and how it was chosen.

    Attributes:
        config: what the estimator runs.
        requested: the ``--profile`` argument.
        profile: the profile used (``sim``, ``real`` or the file's stem).
        reason: why that profile (auto) or ``"requested"``.
        from_autopilot: field -> (value, parameter) taken from the log's parameters.
        vibration_mps2_rthz: the IMU's measured accelerometer noise density.
    """

    config: NavConfig
    requested: str
    profile: str
    reason: str
    from_autopilot: Mapping[str, tuple[float, str]]
    vibration_mps2_rthz: float

    def describe(self) -> list[str]:
        """The lines the replay prints about its configuration."""
        lines = [f"profile: {self.profile} ({self.reason})"]
        if self.from_autopilot:
            lines.append("from the autopilot's parameters: " + ", ".join(
                f"{field} {value:.3g} ({name})" for field, (value, name) in self.from_autopilot.items()))
        return lines


def log_vibration(log: LogData) -> float:
    """The log's accelerometer noise density, m/s^2/sqrt(Hz) (`nav.profile.vibration_mps2_rthz`)."""
    imu = [s for s in log.samples if isinstance(s, ImuSample)]
    if len(imu) < 3:
        return 0.0
    accel = np.array([s.accel_mps2 for s in imu])
    dt = float(np.median(np.diff([s.t_s for s in imu])))
    return nav_profile.vibration_mps2_rthz(accel, dt)


def tune(log: LogData, requested: str = "auto") -> Tuning:
    """Resolve ``--profile`` for a log.

    Raises:
        nav.profile.ProfileError: a profile file that cannot be used.
    """
    vibration = log_vibration(log)
    applied: dict[str, tuple[float, str]] = {}
    if requested == "auto":
        name, reason = nav_profile.choose(vibration)
        prof = nav_profile.load(name)
        if name == "real":
            applied = nav_profile.from_autopilot(log.params)
    else:
        prof = nav_profile.load(requested)
        reason = "requested"
    base = prof.config(**{field: value for field, (value, _) in applied.items()})
    return Tuning(nav_config(log, base), requested, prof.name, reason, MappingProxyType(applied), vibration)
