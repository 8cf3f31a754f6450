"""The flight computer: estimator + autopilot + guidance + control, driven by sensor samples.

`FlightComputer.handle(sample)` is the whole board: every navigation sample
goes to the estimator and power-module readings (`BatterySample`) to the
autopilot's battery state; each IMU sample (250 Hz) also ticks the control
cascade — the autopilot every 25th tick (10 Hz), guidance and the position
loop every 5th (50 Hz), the attitude and rate loops and the mixer every tick — and
`motor_cmd_rad_s` holds the motor speeds until the next IMU sample. Control
and autopilot fly on the estimator's `NavSolution` (or, through `nav_source`,
a companion's: `nav_source.py`) and the raw gyro minus the estimated bias;
nothing here reads truth.

The navigation solution is fetched with the position loop (50 Hz, and always
before the autopilot runs); on the ticks in between the attitude loop
propagates the last solution's attitude with the bias-corrected gyro, the same
strapdown step the filter's own time update takes (PX4's output-predictor
idea), so the filter's full solution is not rebuilt at IMU rate.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from vehicle_sim.autopilot.commander import Autopilot, AutopilotInputs
from vehicle_sim.autopilot.params import NAV_CONFIG_FIELDS, ParamStore
from vehicle_sim.autopilot.status import BatteryState
from vehicle_sim.control.attitude import MOTORS_FLY, MOTORS_IDLE, MOTORS_OFF
from vehicle_sim.control.controller import Controller
from vehicle_sim.control.gains import ControlGains
from vehicle_sim.control.guidance import GoalKind, Guidance
from vehicle_sim.control.vehicle import VehicleModel
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.health import FAULT_NONFINITE_RESET
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.samples import BatterySample, GpsSample, ImuSample, Sample

#: IMU ticks per position-loop tick (250 Hz / 50 Hz) and per autopilot tick (/ 10 Hz);
#: the navigation solution is fetched at the position-loop rate.
POSITION_DIVIDER = 5
AUTOPILOT_DIVIDER = 25


class NavEstimator(Protocol):
    """What the flight computer needs from an estimator (`vehicle_sim.nav.estimator.Estimator`)."""

    def handle(self, sample: Sample) -> None:
        """Take one sensor sample."""
        ...

    def solution(self) -> NavSolution:
        """The current navigation solution."""
        ...


class NavSource(Protocol):
    """Where guidance and control get the navigation solution (the estimator, or a `nav_source.NavSelector`)."""

    def solution(self) -> NavSolution:
        """The solution to fly on now."""
        ...


def gains_from_params(params: ParamStore) -> ControlGains:
    """The controller gains and limits the parameter table sets."""
    p = params
    return ControlGains(
        pos_p_xy=p["MPC_XY_P"],
        pos_p_z=p["MPC_Z_P"],
        pos_i_xy=p["MPC_XY_POS_I"],
        pos_i_z=p["MPC_Z_POS_I"],
        vel_max_xy_mps=p["MPC_XY_VEL_MAX"],
        vel_max_up_mps=max(p["MPC_Z_VEL_MAX_UP"], p["MPC_TKO_SPEED"]),
        vel_max_down_mps=max(p["MPC_Z_VEL_MAX_DN"], p["MPC_LAND_SPEED"]),
        vel_p_xy=p["MPC_XY_VEL_P_ACC"],
        vel_i_xy=p["MPC_XY_VEL_I_ACC"],
        vel_d_xy=p["MPC_XY_VEL_D_ACC"],
        vel_p_z=p["MPC_Z_VEL_P_ACC"],
        vel_i_z=p["MPC_Z_VEL_I_ACC"],
        vel_d_z=p["MPC_Z_VEL_D_ACC"],
        tilt_max_rad=math.radians(p["MPC_TILTMAX_AIR"]),
        thrust_min_frac=p["MPC_THR_MIN"],
        thrust_max_frac=p["MPC_THR_MAX"],
        att_p_roll=p["MC_ROLL_P"],
        att_p_pitch=p["MC_PITCH_P"],
        att_p_yaw=p["MC_YAW_P"],
        att_i=p["MC_ATT_I"],
        yaw_weight=p["MC_YAW_WEIGHT"],
        rate_max_roll_rad_s=math.radians(p["MC_ROLLRATE_MAX"]),
        rate_max_pitch_rad_s=math.radians(p["MC_PITCHRATE_MAX"]),
        rate_max_yaw_rad_s=math.radians(p["MC_YAWRATE_MAX"]),
        rate_p_rp=p["MC_RATE_RP_P"],
        rate_d_rp=p["MC_RATE_RP_D"],
        rate_p_yaw=p["MC_RATE_Y_P"],
        rate_d_yaw=p["MC_RATE_Y_D"],
        rate_d_lpf_hz=p["MC_RATE_D_LPF"],
    )


def nav_config_from_params(params: ParamStore, base: NavConfig | None = None) -> NavConfig:
    """`base` (default `NavConfig()`) with the CDKF_* parameters applied.

    The estimator reads its tuning when it is built, so CDKF_* changes take
    effect at the next flight computer start.
    """
    base = base or NavConfig()
    changes = {}
    for name, field in NAV_CONFIG_FIELDS.items():
        current = getattr(base, field)
        value = params[name]
        changes[field] = type(current)(value)
    return dataclasses.replace(base, **changes)


def _yaw_of(q: np.ndarray) -> float:
    w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class FlightComputer:
    """The simulated board.

    Args:
        params: the parameter table (default: all defaults).
        estimator: the navigation filter; default a `vehicle_sim.nav.estimator.Estimator`
            tuned from the CDKF_* parameters.
        vehicle: the nominal airframe the controllers are tuned for.

    Attributes:
        autopilot: modes, mission and failsafes (the MAVLink layer's command API).
        controller, guidance: the control cascade.
        nav_source: where the solution flown on comes from: the estimator itself, or a
            `vehicle_sim.autopilot.nav_source.NavSelector` over it (``--nav external``).
        nav: the last navigation solution (fetched from ``nav_source`` at 50 Hz).
        motor_cmd_rad_s: (4,) motor speed commands, M1..M4, held between IMU samples.
        last_gps: the last GPS sample (None before the first).
        last_imu: the last IMU sample (None before the first).
    """

    def __init__(
        self,
        params: ParamStore | None = None,
        estimator: NavEstimator | None = None,
        vehicle: VehicleModel | None = None,
    ) -> None:
        self.params = params if params is not None else ParamStore()
        if estimator is None:
            from vehicle_sim.nav.estimator import Estimator

            estimator = Estimator(config=nav_config_from_params(self.params))
        self.estimator = estimator
        self.nav_source: NavSource = estimator
        self.vehicle = vehicle or VehicleModel()
        self.autopilot = Autopilot(self.params)
        self.controller = Controller(self.vehicle, gains_from_params(self.params))
        self.guidance = Guidance()
        self._params_version = self.params.version
        self.nav: NavSolution = estimator.solution()
        self._q_wxyz = np.array(self.nav.q_wxyz, dtype=float)
        self.motor_cmd_rad_s = np.zeros(4)
        self.last_gps: GpsSample | None = None
        self.last_imu: ImuSample | None = None
        self._t_last_fix_s = -math.inf
        self._tick = 0
        self._t_last_pos_s: float | None = None
        self._flying = False
        self._battery: BatteryState | None = None
        self._listeners: list[Callable[[Sample], None]] = []

    def add_sample_listener(self, listener: Callable[[Sample], None]) -> None:
        """Call ``listener`` with every sample this board takes, before it is handled.

        For what a real board would log or stream (HIGHRES_IMU, OPTICAL_FLOW_RAD):
        the MAVLink layer reads the latest of each kind without the flight
        computer keeping them all.
        """
        self._listeners.append(listener)

    @property
    def t_s(self) -> float:
        """Flight-computer time: the last IMU sample's, s."""
        return self.last_imu.t_s if self.last_imu is not None else 0.0

    def handle(self, sample: Sample) -> None:
        """Take one sensor sample; IMU samples also run the control cascade."""
        for listener in self._listeners:
            listener(sample)
        if isinstance(sample, BatterySample):
            self._on_battery(sample)
            return
        self.estimator.handle(sample)
        if isinstance(sample, ImuSample):
            self._control_tick(sample)
        elif isinstance(sample, GpsSample):
            self.last_gps = sample
            if sample.fix_type >= 3:
                self._t_last_fix_s = sample.t_s

    def _on_battery(self, s: BatterySample) -> None:
        """Update the battery state the autopilot reads at its next tick.

        A reading with a non-finite voltage or current is dropped. Without a
        state of charge (``remaining`` < 0: a power module with no fuel gauge)
        the last known one is kept; until one is known there is no battery
        state, so no battery failsafe or arming check.
        """
        if not (math.isfinite(s.voltage_v) and math.isfinite(s.current_a) and math.isfinite(s.remaining)):
            return
        if 0.0 <= s.remaining:
            remaining = min(s.remaining, 1.0)
        elif self._battery is not None:
            remaining = self._battery.remaining
        else:
            return
        self._battery = BatteryState(s.voltage_v, s.current_a, remaining)

    def _estimator_ok(self) -> bool:
        flags = getattr(self.estimator, "fault_flags", 0)
        return not flags & FAULT_NONFINITE_RESET  # the filter had to be restarted

    def _control_tick(self, imu: ImuSample) -> None:
        self.last_imu = imu
        t = imu.t_s
        k = self._tick
        self._tick = k + 1
        position_tick = k % POSITION_DIVIDER == 0
        if position_tick:
            nav = self.nav_source.solution()
            self.nav = nav
            self._q_wxyz[:] = nav.q_wxyz
        else:
            nav = self.nav  # the attitude update propagates _q_wxyz
        ap = self.autopilot
        if k % AUTOPILOT_DIVIDER == 0:
            ap.update(
                AutopilotInputs(
                    t_s=t,
                    nav=nav,
                    estimator_ok=self._estimator_ok(),
                    gps_fix_type=self.last_gps.fix_type if self.last_gps else 0,
                    t_last_gps_fix_s=self._t_last_fix_s,
                    thrust_fraction_of_hover=self.controller.thrust_fraction_of_hover,
                    battery=self._battery,
                )
            )
        armed = ap.armed
        goal = ap.goal
        flying = armed and goal.kind != GoalKind.IDLE
        controller = self.controller
        if flying and not self._flying:
            # Lift-off (or re-engaging after a landing): start from rest where we are.
            controller.reset()
            self.guidance.reset(nav.pos_ned_m, _yaw_of(nav.q_wxyz))
            self._t_last_pos_s = None
        self._flying = flying
        in_air = ap.in_air
        if position_tick:
            if self.params.version != self._params_version:
                self._params_version = self.params.version
                controller.set_gains(gains_from_params(self.params))
            dt = POSITION_DIVIDER * imu.dt_s if self._t_last_pos_s is None else t - self._t_last_pos_s
            self._t_last_pos_s = t
            if flying:
                p = self.params
                self.guidance.update(
                    goal, nav.pos_ned_m, dt, p["MPC_ACC_HOR"], p["MPC_ACC_VERT"], p["NAV_LOOKAHEAD"]
                )
                controller.position_update(self.guidance, nav.pos_ned_m, nav.vel_ned_mps, in_air, dt)
        mode = MOTORS_FLY if flying else MOTORS_IDLE if armed else MOTORS_OFF
        self.motor_cmd_rad_s = controller.attitude_update(
            mode, self._q_wxyz, imu.gyro_rad_s, nav.gyro_bias_rad_s, in_air, imu.dt_s, not position_tick
        )
