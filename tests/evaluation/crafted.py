"""Hand-made histories with known answers for the report tests."""

import numpy as np

from vehicle_sim.autopilot.mission import MavCmd, MavFrame, MissionItem
from vehicle_sim.autopilot.status import Event, EventKind, LandedState, Severity
from vehicle_sim.evaluation.recorder import Recording
from vehicle_sim.simulate import AidHistory, EstimateHistory, SetpointHistory, SimResult, TruthHistory


def sim_result(t, nav_pos, true_pos, pos_sp, mission=(), mission_ned=None, seq=None, events=(), aid=(),
               nav_vel=None, true_vel=None, in_air=None, exit_reason="duration"):
    n = len(t)
    z3 = np.zeros((n, 3))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    in_air = np.ones(n, bool) if in_air is None else in_air
    landed = np.where(in_air, int(LandedState.IN_AIR), int(LandedState.ON_GROUND))
    return SimResult(
        t_s=np.asarray(t, float),
        truth=TruthHistory(np.asarray(true_pos, float), z3 if true_vel is None else true_vel, q, z3, z3,
                           ~in_air, np.ones(n), z3),
        estimate=EstimateHistory(np.asarray(nav_pos, float), z3 if nav_vel is None else nav_vel, q, z3, z3,
                                 np.ones(n), np.ones(n), np.ones(n, bool)),
        setpoints=SetpointHistory(np.asarray(pos_sp, float), z3, z3, q, np.ones(n), np.zeros((n, 4)),
                                  np.zeros(n, int), np.ones(n, bool), landed,
                                  np.zeros(n, int) if seq is None else np.asarray(seq)),
        aid=tuple(aid),
        events=tuple(events),
        final_status=None,
        mission=tuple(mission),
        mission_ned_m=np.zeros((0, 3)) if mission_ned is None else np.asarray(mission_ned, float),
        nav_origin_ned_m=np.zeros(3),
        exit_reason=exit_reason,
    )


def reached(t_s, seq):
    return Event(t_s, EventKind.ITEM_REACHED, Severity.INFO, f"Reached item {seq}", seq)


def takeoff_item(seq, lat_deg, lon_deg):
    return MissionItem(seq, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_TAKEOFF, x=round(lat_deg * 1e7),
                       y=round(lon_deg * 1e7), z=5.0)


def aid_history(source, rejected):
    m = len(rejected)
    z = np.zeros((m, 1))
    return AidHistory(source, np.arange(m, dtype=float), z, z + 1.0, z, ~np.asarray(rejected), np.asarray(rejected))


def recording(t, est_pos, true_pos, offset, P_diag, q_est=None, q_true=None, gps=None):
    k = len(t)
    z3 = np.zeros((k, 3))
    q1 = np.tile([1.0, 0.0, 0.0, 0.0], (k, 1))
    P = np.tile(np.diag(P_diag), (k, 1, 1))
    gps_t, gps_pos, gps_true = gps if gps is not None else (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    return Recording(
        t_s=np.asarray(t, float), pos_ned_m=np.asarray(est_pos, float), vel_ned_mps=z3,
        q_wxyz=q1 if q_est is None else q_est, accel_bias_mps2=z3, gyro_bias_rad_s=z3, P15=P,
        true_pos_ned_m=np.asarray(true_pos, float), true_vel_ned_mps=z3, true_q_wxyz=q1 if q_true is None else q_true,
        true_accel_bias_mps2=z3, true_gyro_bias_rad_s=z3, gps_t_pps_s=gps_t, gps_pos_ned_m=gps_pos,
        gps_true_pos_ned_m=gps_true, origin_offset_ned_m=np.asarray(offset, float),
        update_us={"imu": np.array([10.0, 30.0, 20.0]), "gps": np.array([100.0]), "baro": np.array([5.0, 7.0])},
        t_aligned_s=0.0,
    )
