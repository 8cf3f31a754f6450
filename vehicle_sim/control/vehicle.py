"""The flight computer's nominal airframe: what the controllers believe about the vehicle.

A real board is configured with its airframe (mass, inertia, geometry, motor
constants); it does not read the physics. `simulate` builds this from the
world's airframe so the two agree unless a test perturbs them on purpose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GRAVITY_MPS2 = 9.80665

# Indices into `VehicleModel.as_array()`, the form the compiled kernels take.
V_MASS, V_JX, V_JY, V_JZ, V_ARM, V_KT, V_KAPPA, V_TMAX, V_TMIN, V_TIDLE, V_HOVER_OMEGA = range(11)
N_VEHICLE = 11


@dataclass(frozen=True, slots=True)
class VehicleModel:
    """Nominal airframe constants (defaults: the 1.8 kg, 65 cm quad X of the paper).

    Attributes:
        mass_kg: all-up mass.
        inertia_kg_m2: principal inertia (Ixx, Iyy, Izz), FRD.
        arm_offset_m: motor offset along body x and y, a = L/sqrt(2).
        thrust_coeff_n_per_rad2_s2: k_T, thrust per motor = k_T * omega^2.
        torque_ratio_m: kappa = k_Q / k_T, yaw torque per newton of thrust.
        omega_max_rad_s: top motor speed.
        min_thrust_fraction: lowest per-motor thrust the mixer commands in flight,
            fraction of the per-motor maximum.
        idle_thrust_fraction: per-motor thrust while armed on the ground.
    """

    mass_kg: float = 1.8
    inertia_kg_m2: tuple[float, float, float] = (0.03, 0.03, 0.05)
    arm_offset_m: float = 0.230
    thrust_coeff_n_per_rad2_s2: float = 2.5e-5
    torque_ratio_m: float = 0.02
    omega_max_rad_s: float = 600.0
    min_thrust_fraction: float = 0.05
    idle_thrust_fraction: float = 0.05

    @property
    def motor_thrust_max_n(self) -> float:
        """Per-motor thrust at full speed, N."""
        return self.thrust_coeff_n_per_rad2_s2 * self.omega_max_rad_s**2

    @property
    def hover_thrust_n(self) -> float:
        """Collective thrust that balances gravity, N."""
        return self.mass_kg * GRAVITY_MPS2

    @property
    def hover_omega_rad_s(self) -> float:
        """Motor speed in hover, rad/s."""
        return math.sqrt(self.hover_thrust_n / 4.0 / self.thrust_coeff_n_per_rad2_s2)

    def as_array(self) -> np.ndarray:
        """The constants packed for the compiled kernels, indexed by the ``V_*`` constants."""
        return np.array(
            [
                self.mass_kg,
                *self.inertia_kg_m2,
                self.arm_offset_m,
                self.thrust_coeff_n_per_rad2_s2,
                self.torque_ratio_m,
                self.motor_thrust_max_n,
                self.min_thrust_fraction * self.motor_thrust_max_n,
                self.idle_thrust_fraction * self.motor_thrust_max_n,
                self.hover_omega_rad_s,
            ]
        )
