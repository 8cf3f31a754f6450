"""The airframe: the paper's 1.8 kg, 650 mm quad-X (docs/sensors-and-vehicle.md section 1).

One frozen dataclass with the unit in every field name. Motor numbering and spin
follow PX4 (section 6.3): M1 front-right CCW, M2 rear-left CCW, M3 front-left CW,
M4 rear-right CW; a CCW prop's reaction yaws the body nose-right (+z, FRD).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vehicle_sim.world.config import check, load_toml


@dataclass(frozen=True, slots=True)
class Airframe:
    """Quadrotor constants.

    Attributes:
        mass_kg: all-up mass.
        arm_length_m: centre to motor axis (half the 650 mm diagonal).
        inertia_kg_m2: principal moments (Ixx, Iyy, Izz) about the CG, FRD.
        thrust_coeff_n_per_rad2_s2: k_T in T = k_T Omega^2 per rotor.
        yaw_moment_ratio_m: kappa = k_Q / k_T (yaw reaction torque per newton of thrust).
        omega_max_rad_s: rotor speed saturation; commands are clipped to [0, this].
        motor_time_constant_s: first-order lag of rotor speed to its command.
        rotor_drag_per_s: momentum drag a = -mu v_rel (body x/y) at hover rotor speed;
            scales with the mean rotor speed.
        drag_area_m2: body C_D * A (= m / ballistic coefficient); 0 disables body drag.
        air_density_kg_m3: air density for body drag.
        rotor_inertia_kg_m2: one rotor's inertia, for gyroscopic torque; 0 disables it.
        cg_height_m: height of the CG above the ground when landed (the CG sits at
            NED down = 0 on the ground; sensors add this to measure height above ground).
        gravity_mps2: local gravity.
    """

    mass_kg: float = 1.8
    arm_length_m: float = 0.325
    inertia_kg_m2: tuple[float, float, float] = (0.03, 0.03, 0.05)
    thrust_coeff_n_per_rad2_s2: float = 2.5e-5
    yaw_moment_ratio_m: float = 0.02
    omega_max_rad_s: float = 600.0
    motor_time_constant_s: float = 0.04
    rotor_drag_per_s: float = 0.15
    drag_area_m2: float = 0.018
    air_density_kg_m3: float = 1.225
    rotor_inertia_kg_m2: float = 3.0e-5
    cg_height_m: float = 0.15
    gravity_mps2: float = 9.80665

    def __post_init__(self) -> None:
        check(self.mass_kg > 0.0, "mass_kg", f"must be > 0, got {self.mass_kg}")
        check(self.arm_length_m > 0.0, "arm_length_m", f"must be > 0, got {self.arm_length_m}")
        check(all(i > 0.0 for i in self.inertia_kg_m2), "inertia_kg_m2", "moments must be > 0")
        ixx, iyy, izz = self.inertia_kg_m2
        check(
            ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy,
            "inertia_kg_m2",
            "moments violate the triangle inequality",
        )
        check(self.thrust_coeff_n_per_rad2_s2 > 0.0, "thrust_coeff_n_per_rad2_s2", "must be > 0")
        check(self.yaw_moment_ratio_m > 0.0, "yaw_moment_ratio_m", "must be > 0")
        check(self.omega_max_rad_s > 0.0, "omega_max_rad_s", "must be > 0")
        check(self.motor_time_constant_s > 0.0, "motor_time_constant_s", "must be > 0")
        check(self.rotor_drag_per_s >= 0.0, "rotor_drag_per_s", "must be >= 0")
        check(self.drag_area_m2 >= 0.0, "drag_area_m2", "must be >= 0")
        check(self.air_density_kg_m3 > 0.0, "air_density_kg_m3", "must be > 0")
        check(self.rotor_inertia_kg_m2 >= 0.0, "rotor_inertia_kg_m2", "must be >= 0")
        check(self.cg_height_m >= 0.0, "cg_height_m", "must be >= 0")
        check(self.gravity_mps2 > 0.0, "gravity_mps2", "must be > 0")
        check(
            4.0 * self.max_thrust_per_motor_n > self.mass_kg * self.gravity_mps2,
            "omega_max_rad_s",
            "the motors cannot lift the airframe (4 T_max <= m g)",
        )

    @classmethod
    def from_toml(cls, path: str | Path, table: str | None = "airframe") -> Airframe:
        """Load from the [airframe] table of a TOML file (table=None: the whole file).

        Raises:
            ConfigError: naming the file and the bad or unknown key.
        """
        return load_toml(cls, path, table)

    @property
    def motor_offset_m(self) -> float:
        """Motor offset from each body axis, a = L / sqrt(2), m."""
        return self.arm_length_m / math.sqrt(2.0)

    @property
    def max_thrust_per_motor_n(self) -> float:
        """Thrust of one rotor at omega_max, N."""
        return self.thrust_coeff_n_per_rad2_s2 * self.omega_max_rad_s**2

    @property
    def hover_omega_rad_s(self) -> float:
        """Rotor speed at which four rotors carry the weight, rad/s."""
        return math.sqrt(self.mass_kg * self.gravity_mps2 / (4.0 * self.thrust_coeff_n_per_rad2_s2))
