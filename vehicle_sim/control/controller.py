"""The cascade in one object: guidance setpoint -> position loop (50 Hz) -> attitude loop (250 Hz).

`Controller` owns the compiled kernels' state and output buffers, so a tick is
one kernel call on preallocated arrays; the flight computer decides when each
loop runs and what it flies on (the navigation solution, never truth).
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.control.attitude import (
    B_GAINS,
    B_LOG,
    B_OMEGA,
    B_POS_OUT,
    B_STATE,
    B_VEHICLE,
    L_THRUST,
    N_BUF,
    attitude_tick,
)
from vehicle_sim.control.gains import ControlGains
from vehicle_sim.control.guidance import Guidance
from vehicle_sim.control.position import N_POS_STATE, O_Q_DES, O_THRUST_NED, position_step
from vehicle_sim.control.vehicle import GRAVITY_MPS2, VehicleModel


class Controller:
    """Position, velocity, attitude and rate loops plus the mixer.

    Args:
        vehicle: the nominal airframe.
        gains: loop gains and limits.

    Attributes:
        pos_out: thrust NED (N), q_des, v_des, a_des (see `position` layout).
        att_log: rate setpoint, torque, collective, yaw kept (see `attitude` layout).
        omega_cmd_rad_s: (4,) the motor speed commands M1..M4.
    """

    def __init__(self, vehicle: VehicleModel, gains: ControlGains) -> None:
        self.vehicle = vehicle
        # The attitude loop's arrays are views of one buffer (`attitude.attitude_tick`).
        self._att_buf = np.zeros(N_BUF)
        buf = self._att_buf
        self.pos_out = buf[B_POS_OUT:B_STATE]
        self._att_state = buf[B_STATE:B_GAINS]
        self._gains_arr = buf[B_GAINS:B_VEHICLE]
        self._vehicle_arr = buf[B_VEHICLE:B_OMEGA]
        self.omega_cmd_rad_s = buf[B_OMEGA:B_LOG]
        self.att_log = buf[B_LOG:N_BUF]
        self._vehicle_arr[:] = vehicle.as_array()
        self._gains_arr[:] = gains.as_array()
        self.gains = gains
        self._pos_state = np.zeros(N_POS_STATE)
        self.pos_out[O_THRUST_NED + 2] = -vehicle.hover_thrust_n
        self.pos_out[O_Q_DES] = 1.0

    def set_gains(self, gains: ControlGains) -> None:
        """Swap in new gains (parameter change); the loop states carry on."""
        self.gains = gains
        self._gains_arr[:] = gains.as_array()

    def reset(self) -> None:
        """Clear integrators and filters (on the ground, before a takeoff)."""
        self._pos_state[:] = 0.0
        self._att_state[:] = 0.0
        self.pos_out[:] = 0.0
        self.pos_out[O_THRUST_NED + 2] = -self.vehicle.hover_thrust_n
        self.pos_out[O_Q_DES] = 1.0

    def position_update(
        self,
        guidance: Guidance,
        pos_ned_m: np.ndarray,
        vel_ned_mps: np.ndarray,
        integrate: bool,
        dt_s: float,
    ) -> None:
        """Run the position and velocity loops on the current guidance setpoint.

        Args:
            guidance: setpoint source (read in place).
            pos_ned_m, vel_ned_mps: estimated position and velocity NED.
            integrate: False holds the integrators.
            dt_s: time since the last call, s.
        """
        position_step(
            guidance.p_sp_ned_m,
            guidance.v_ff_ned_mps,
            guidance.a_ff_ned_mps2,
            guidance.yaw_sp_rad,
            guidance.xy_pos_mode,
            guidance.z_pos_mode,
            pos_ned_m,
            vel_ned_mps,
            integrate,
            self._pos_state,
            self._gains_arr,
            self._vehicle_arr,
            dt_s,
            self.pos_out,
        )

    def attitude_update(
        self,
        motor_mode: int,
        q_wxyz: np.ndarray,
        gyro_raw_rad_s: np.ndarray,
        gyro_bias_rad_s: np.ndarray,
        integrate: bool,
        dt_s: float,
        propagate: bool = False,
    ) -> np.ndarray:
        """Run the attitude and rate loops and the mixer.

        Args:
            motor_mode: `attitude.MOTORS_OFF`, `MOTORS_IDLE` or `MOTORS_FLY`.
            q_wxyz: estimated attitude body->NED.
            gyro_raw_rad_s: gyro reading, body FRD.
            gyro_bias_rad_s: its estimated bias.
            integrate: False holds the angle integrator.
            dt_s: tick length, s.
            propagate: first advance q_wxyz in place by this tick's bias-corrected
                gyro (`attitude.propagate_attitude`), in the same compiled call.

        Returns:
            The motor speed commands (the `omega_cmd_rad_s` buffer).
        """
        attitude_tick(propagate, motor_mode, q_wxyz, gyro_raw_rad_s, gyro_bias_rad_s, integrate, dt_s, self._att_buf)
        return self.omega_cmd_rad_s

    @property
    def thrust_fraction_of_hover(self) -> float:
        """Last collective over the hover thrust (about 1 in steady flight)."""
        if self.att_log[L_THRUST] == 0.0:
            return 0.0
        return float(self.att_log[L_THRUST]) / (self.vehicle.mass_kg * GRAVITY_MPS2)
