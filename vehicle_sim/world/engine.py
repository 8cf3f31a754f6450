"""The world's compiled main loop: physics at 1 kHz plus every sensor, in one call.

`run` advances the physics (`dynamics.step`) and the wind (`wind.wind_step`)
step by step with the motor command held, and at each sensor's epochs calls that
sensor's kernel, writing one row per sample into ``out``. It contains no
equations of its own: it schedules the modules' kernels, so the tests of those
kernels test what the world runs. `World` (world.py) owns the arrays and turns
rows into sample objects.

All float state lives in one vector and all constants in another, with named
offsets below (Python call overhead grows with the argument count, and `run` is
called every 4 ms). Noise comes from per-stream blocks of standard normals (one
stream per sensor, each from its own seeded generator); `run` stops at a step
boundary when a stream cannot cover one more step, and `World` refills it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba
import numpy as np

from vehicle_sim.world import battery, dynamics, wind
from vehicle_sim.world.sensors import baro, flow, gps, imu, mag, power, rangefinder


def _offsets(**sizes: int) -> dict[str, tuple[int, int]]:
    out, at = {}, 0
    for name, n in sizes.items():
        out[name] = (at, at + n)
        at += n
    return out


#: Max turbulence filter states (Dryden: 1 + 2 + 2).
MAX_WIND_STATES = 5
STATE_LAYOUT = _offsets(
    x=dynamics.N_STATES,
    wind_now=3,
    force=3,
    imu_omega_sum=3,
    imu_force_sum=3,
    imu=imu.N_STATE,
    mag=mag.N_STATE,
    baro=baro.N_STATE,
    flow=flow.N_STATE,
    flow_acc=flow.N_ACC,
    gps=gps.N_STATE,
    battery=battery.N_STATE,
    power=power.N_STATE,
    wind=MAX_WIND_STATES,
    imu_vib=imu.N_VIB_STATE,
)
PARAM_LAYOUT = _offsets(
    dyn=dynamics.N_PARAMS,
    imu=imu.N_PARAMS,
    mag=mag.N_PARAMS,
    baro=baro.N_PARAMS,
    flow=flow.N_PARAMS,
    range=rangefinder.N_PARAMS,
    gps=gps.N_PARAMS,
    battery=battery.N_PARAMS,
    power=power.N_PARAMS,
    wind_mean=3,
    field_ned=3,
    scalars=4,
)
N_STATE = STATE_LAYOUT["imu_vib"][1]
N_PARAM = PARAM_LAYOUT["scalars"][1]
# Numba needs plain int globals.
X0, X1 = STATE_LAYOUT["x"]
WN0, WN1 = STATE_LAYOUT["wind_now"]
F0, F1 = STATE_LAYOUT["force"]
IO0, _ = STATE_LAYOUT["imu_omega_sum"]
IF0, _ = STATE_LAYOUT["imu_force_sum"]
IMU0, IMU1 = STATE_LAYOUT["imu"]
MAG0, MAG1 = STATE_LAYOUT["mag"]
BARO0, BARO1 = STATE_LAYOUT["baro"]
FLOW0, FLOW1 = STATE_LAYOUT["flow"]
FACC0, FACC1 = STATE_LAYOUT["flow_acc"]
GPS0, GPS1 = STATE_LAYOUT["gps"]
BAT0, BAT1 = STATE_LAYOUT["battery"]
POW0, POW1 = STATE_LAYOUT["power"]
W0, _ = STATE_LAYOUT["wind"]
VIB0, VIB1 = STATE_LAYOUT["imu_vib"]
PD0, PD1 = PARAM_LAYOUT["dyn"]
PI0, PI1 = PARAM_LAYOUT["imu"]
PM0, PM1 = PARAM_LAYOUT["mag"]
PB0, PB1 = PARAM_LAYOUT["baro"]
PF0, PF1 = PARAM_LAYOUT["flow"]
PR0, PR1 = PARAM_LAYOUT["range"]
PG0, PG1 = PARAM_LAYOUT["gps"]
PBAT0, PBAT1 = PARAM_LAYOUT["battery"]
PPOW0, PPOW1 = PARAM_LAYOUT["power"]
PWM0, PWM1 = PARAM_LAYOUT["wind_mean"]
PFN0, PFN1 = PARAM_LAYOUT["field_ned"]
P_CG_HEIGHT, P_HOME_ALT, P_DT, P_BARO_AIRFRAME = range(PARAM_LAYOUT["scalars"][0], PARAM_LAYOUT["scalars"][1])
# Blocks of the rigid-body state x (`dynamics`), as plain ints for slicing in kernels.
P0, P1 = dynamics.I_POS, dynamics.I_POS + 3
V0, V1 = dynamics.I_VEL, dynamics.I_VEL + 3
Q0, Q1 = dynamics.I_QUAT, dynamics.I_QUAT + 4

# Output row layout: [kind, t_s, payload...].
ROW_KIND, ROW_T = 0, 1
N_COLS = 12
KIND_IMU, KIND_MAG, KIND_BARO, KIND_FLOW, KIND_RANGE, KIND_GPS, KIND_POWER = 0, 1, 2, 3, 4, 5, 6
N_SENSORS = 7

# Noise streams.
STREAM_WIND, STREAM_IMU, STREAM_MAG, STREAM_BARO, STREAM_FLOW, STREAM_RANGE, STREAM_GPS, STREAM_POWER = range(8)
N_STREAMS = 8
#: Normals a stream must hold to be sure of covering one more physics step.
MAX_NOISE_PER_STEP = max(
    MAX_WIND_STATES,
    imu.N_NOISE,
    mag.N_NOISE + mag.N_RESIDUAL_NOISE,
    baro.N_NOISE,
    flow.N_NOISE,
    rangefinder.N_NOISE,
    gps.N_NOISE,
    power.N_NOISE,
)

# Tables packed as row blocks of one 2D array (see `pack_tables`).
TAB_WIND_A, TAB_WIND_L, TAB_WIND_C, TAB_GUSTS, TAB_MAG_EVENTS, TAB_BARO_EVENTS, TAB_FLOW_EVENTS = range(7)
TAB_MAG_PLACES = 7
N_TABLES = 8

# Integer state: counters, the sensor periods (steps), the noise cursors, then
# (first row, rows, columns) of each table. I_ROW0 is the row of ``out`` the
# next sample goes to.
I_STEP, I_ON_GROUND, I_STEPS_DONE, I_ROWS, I_N_WIND, I_BAD_CMD, I_ROW0 = 0, 1, 2, 3, 4, 5, 6
I_PERIODS = 7
I_CURSORS = I_PERIODS + N_SENSORS
I_TABLES = I_CURSORS + N_STREAMS
N_ISTATE = I_TABLES + 3 * N_TABLES


def pack_tables(tables: list[np.ndarray], ist: np.ndarray) -> np.ndarray:
    """Stack the 2D tables (in TAB_* order) into one array; record their places in ist."""
    width = max([1] + [t.shape[1] for t in tables])
    packed = np.zeros((max(1, sum(t.shape[0] for t in tables)), width))
    row = 0
    for i, t in enumerate(tables):
        packed[row : row + t.shape[0], : t.shape[1]] = t
        ist[I_TABLES + 3 * i : I_TABLES + 3 * i + 3] = row, t.shape[0], t.shape[1]
        row += t.shape[0]
    return packed


@numba.njit(cache=True, error_model="numpy")
def _table(tables: np.ndarray, ist: np.ndarray, which: int) -> np.ndarray:
    i = I_TABLES + 3 * which
    return tables[ist[i] : ist[i] + ist[i + 1], : ist[i + 2]]


@numba.njit(cache=True, error_model="numpy")
def _take(noise: np.ndarray, ist: np.ndarray, stream: int, n: int) -> np.ndarray:
    c = ist[I_CURSORS + stream]
    ist[I_CURSORS + stream] = c + n
    return noise[stream, c : c + n]


@numba.njit(cache=True, error_model="numpy")
def _window_offset(events: np.ndarray, t_s: float, cols: int, out: np.ndarray) -> None:
    """Sum columns 2.. of events (t_start, t_end, values...) active at t_s into out."""
    for j in range(cols):
        out[j] = 0.0
    for e in range(events.shape[0]):
        if events[e, 0] <= t_s < events[e, 1]:
            for j in range(cols):
                out[j] += events[e, 2 + j]


def _run(
    n_steps: int,
    cmd: np.ndarray,
    st: np.ndarray,
    par: np.ndarray,
    ist: np.ndarray,
    tables: np.ndarray,
    noise: np.ndarray,
    out: np.ndarray,
) -> None:
    """Advance up to n_steps physics steps, appending sample rows to out.

    Args:
        n_steps: physics steps wanted.
        cmd: rotor-speed command, rad/s (4,), held.
        st: float state (`STATE_LAYOUT`), advanced in place.
        par: constants (`PARAM_LAYOUT`).
        ist: int state (I_*), advanced in place; sets I_STEPS_DONE (fewer than
            n_steps when a noise stream ran low), I_ROWS (rows written, from
            I_ROW0 on; I_ROW0 moves past them) and I_BAD_CMD.
        tables: `pack_tables` of the wind model (`wind.TurbulenceFilter`,
            `wind.gust_table`), the scheduled faults (t_start, t_end, values...) and
            the magnetic anomalies' places (`mag.mag_anomaly_body`).
        noise: (N_STREAMS, block) standard normals.
        out: sample rows (kind, t, payload); needs room for every sample of n_steps
            after row I_ROW0.
    """
    ist[I_STEPS_DONE] = 0
    ist[I_ROWS] = 0
    ist[I_BAD_CMD] = 0
    for i in range(4):
        if not np.isfinite(cmd[i]):
            ist[I_BAD_CMD] = 1
            return
    wind_a = _table(tables, ist, TAB_WIND_A)
    wind_l = _table(tables, ist, TAB_WIND_L)
    wind_c = _table(tables, ist, TAB_WIND_C)
    gusts = _table(tables, ist, TAB_GUSTS)
    mag_events = _table(tables, ist, TAB_MAG_EVENTS)
    baro_events = _table(tables, ist, TAB_BARO_EVENTS)
    flow_events = _table(tables, ist, TAB_FLOW_EVENTS)
    mag_places = _table(tables, ist, TAB_MAG_PLACES)
    work = np.empty((5, dynamics.N_STATES))
    x = st[X0:X1]
    wind_now = st[WN0:WN1]
    force = st[F0:F1]
    imu_s = st[IMU0:IMU1]
    mag_s = st[MAG0:MAG1]
    baro_s = st[BARO0:BARO1]
    flow_s = st[FLOW0:FLOW1]
    flow_acc = st[FACC0:FACC1]
    gps_s = st[GPS0:GPS1]
    bat_s = st[BAT0:BAT1]
    pow_s = st[POW0:POW1]
    vib_s = st[VIB0:VIB1]
    n_wind = ist[I_N_WIND]
    wind_state = st[W0 : W0 + n_wind]
    dyn_p = par[PD0:PD1]
    imu_p = par[PI0:PI1]
    mag_p = par[PM0:PM1]
    baro_p = par[PB0:PB1]
    flow_p = par[PF0:PF1]
    range_p = par[PR0:PR1]
    gps_p = par[PG0:PG1]
    bat_p = par[PBAT0:PBAT1]
    pow_p = par[PPOW0:PPOW1]
    wind_mean = par[PWM0:PWM1]
    field_ned = par[PFN0:PFN1]
    cg_h = par[P_CG_HEIGHT]
    home_alt_m = par[P_HOME_ALT]
    dt_s = par[P_DT]
    weight_n = dyn_p[dynamics.P_MASS] * dyn_p[dynamics.P_G]
    p_imu = ist[I_PERIODS + KIND_IMU]
    p_mag = ist[I_PERIODS + KIND_MAG]
    p_baro = ist[I_PERIODS + KIND_BARO]
    p_flow = ist[I_PERIODS + KIND_FLOW]
    p_range = ist[I_PERIODS + KIND_RANGE]
    p_gps = ist[I_PERIODS + KIND_GPS]
    p_power = ist[I_PERIODS + KIND_POWER]
    block = noise.shape[1]
    tmp3 = np.empty(3)
    tmp3b = np.empty(3)
    cmd_capped = np.empty(4)
    omega_max = dyn_p[dynamics.P_OMEGA_MAX]
    body = np.empty(3)
    vibrating = imu_p[imu.P_VIB_ON] != 0.0
    mag_residual = mag_p[mag.P_RES_DRIVE] > 0.0
    baro_airframe = par[P_BARO_AIRFRAME] != 0.0
    imu_gyro_sum = st[IO0 : IO0 + 3]
    imu_accel_sum = st[IF0 : IF0 + 3]
    row0 = ist[I_ROW0]
    rows = row0
    done = 0
    for _ in range(n_steps):
        low = False
        for s in range(N_STREAMS):
            if ist[I_CURSORS + s] + MAX_NOISE_PER_STEP > block:
                low = True
        if low:
            break
        k = ist[I_STEP]
        t = k * dt_s
        wind.wind_step(
            t, wind_state, wind_a, wind_l, wind_c, _take(noise, ist, STREAM_WIND, n_wind), wind_mean, gusts, wind_now
        )
        # A sagging pack caps the motors' speed (no cap while it is healthy).
        reach = battery.omega_limit_fraction(bat_s, bat_p)
        motor_cmd = cmd
        if reach < 1.0:
            for i in range(4):
                cmd_capped[i] = min(cmd[i], reach * omega_max)
            motor_cmd = cmd_capped
        og = dynamics.step(x, motor_cmd, wind_now, dt_s, dyn_p, work, ist[I_ON_GROUND] != 0, force)
        ist[I_ON_GROUND] = 1 if og else 0
        battery.battery_step(x[dynamics.I_ROTOR : dynamics.I_ROTOR + 4], dt_s, bat_s, bat_p)
        k += 1
        ist[I_STEP] = k
        t = k * dt_s
        if vibrating:
            imu.imu_vibrate(
                x[dynamics.I_ROTOR : dynamics.I_ROTOR + 4],
                dt_s,
                vib_s,
                imu_p,
                x[dynamics.I_OMEGA : dynamics.I_OMEGA + 3],
                force,
                imu_gyro_sum,
                imu_accel_sum,
            )
        else:
            for i in range(3):
                st[IO0 + i] += x[dynamics.I_OMEGA + i]
                st[IF0 + i] += force[i]
        flow.flow_accumulate(x, cg_h, dt_s, flow_acc)

        if k % p_imu == 0:
            for i in range(3):
                tmp3[i] = st[IO0 + i] / p_imu
                tmp3b[i] = st[IF0 + i] / p_imu
                st[IO0 + i] = 0.0
                st[IF0 + i] = 0.0
            row = out[rows]
            row[ROW_KIND] = KIND_IMU
            row[ROW_T] = t
            temp = imu.imu_temperature_c(t, imu_p)
            imu.imu_measure(
                tmp3, tmp3b, temp, imu_s, imu_p, _take(noise, ist, STREAM_IMU, imu.N_NOISE), row[2:5], row[5:8]
            )
            row[8] = temp
            rows += 1
        if k % p_mag == 0:
            b0, b1, b2 = dynamics.ned_to_body(x[Q0:Q1], field_ned[0], field_ned[1], field_ned[2])
            body[0], body[1], body[2] = b0, b1, b2
            _window_offset(mag_events, t, 3, tmp3)
            if mag_places.shape[0]:
                mag.mag_anomaly_body(x[P0:P1], x[Q0:Q1], mag_places, tmp3)
            if mag_residual:
                mag.mag_residual_step(mag_s, mag_p, _take(noise, ist, STREAM_MAG, mag.N_RESIDUAL_NOISE), tmp3)
            row = out[rows]
            row[ROW_KIND] = KIND_MAG
            row[ROW_T] = t
            mag.mag_measure(
                body,
                bat_s[battery.S_MOTOR_CURRENT],
                tmp3,
                mag_s,
                mag_p,
                _take(noise, ist, STREAM_MAG, mag.N_NOISE),
                row[2:5],
            )
            rows += 1
        if k % p_baro == 0:
            _window_offset(baro_events, t, 1, tmp3)
            thrust = dyn_p[dynamics.P_KT] * dynamics.sum_sq4(x, dynamics.I_ROTOR)
            if baro_airframe:
                a0, a1, a2 = dynamics.ned_to_body(
                    x[Q0:Q1], x[V0] - wind_now[0], x[V0 + 1] - wind_now[1], x[V0 + 2] - wind_now[2]
                )
                body[0], body[1], body[2] = a0, a1, a2
                tmp3[0] += baro.baro_airframe_error_m(thrust / weight_n, body, baro_p)
            alt = baro.baro_measure(
                home_alt_m - x[dynamics.I_POS + 2],
                cg_h - x[dynamics.I_POS + 2],
                thrust / weight_n,
                tmp3[0],
                baro_s,
                baro_p,
                _take(noise, ist, STREAM_BARO, baro.N_NOISE),
            )
            row = out[rows]
            row[ROW_KIND] = KIND_BARO
            row[ROW_T] = t
            row[2] = alt
            row[3] = baro.pressure_pa(alt)
            rows += 1
        if k % p_flow == 0:
            dropout = False
            for e in range(flow_events.shape[0]):
                if flow_events[e, 0] <= t < flow_events[e, 1]:
                    dropout = True
            row = out[rows]
            row[ROW_KIND] = KIND_FLOW
            row[ROW_T] = t
            row[2] = flow_acc[flow.A_TIME]
            q = flow.flow_measure(
                flow_acc, dropout, flow_s, flow_p, _take(noise, ist, STREAM_FLOW, flow.N_NOISE), row[3:5], row[5:8]
            )
            row[8] = q
            for i in range(flow.N_ACC):
                flow_acc[i] = 0.0
            flow_acc[flow.A_MIN_RANGE] = np.inf
            rows += 1
        if k % p_range == 0:
            d, valid = rangefinder.range_measure(
                flow.boresight_range_m(x, cg_h), range_p, _take(noise, ist, STREAM_RANGE, rangefinder.N_NOISE)
            )
            row = out[rows]
            row[ROW_KIND] = KIND_RANGE
            row[ROW_T] = t
            row[2] = d
            row[3] = 1.0 if valid else 0.0
            rows += 1
        if k % p_power == 0:
            row = out[rows]
            row[ROW_KIND] = KIND_POWER
            row[ROW_T] = t
            power.power_measure(bat_s, pow_s, pow_p, _take(noise, ist, STREAM_POWER, power.N_NOISE), row[2:5])
            rows += 1
        if k % p_gps == 0:
            row = out[rows]
            row[ROW_KIND] = KIND_GPS
            row[ROW_T] = t
            gps.gps_measure(
                x[P0:P1], x[V0:V1], gps_s, gps_p, _take(noise, ist, STREAM_GPS, gps.N_NOISE), row[2:5], row[5:8]
            )
            rows += 1
        done += 1
    ist[I_STEPS_DONE] = done
    ist[I_ROWS] = rows - row0
    ist[I_ROW0] = rows


# Derived truth (`truth_extras`).
TRUTH_ACCEL, TRUTH_GYRO_BIAS, TRUTH_ACCEL_BIAS, TRUTH_MAG_BIAS = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
TRUTH_TEMP, TRUTH_BARO_BIAS = 12, 13
N_TRUTH = 14


@numba.njit(cache=True, error_model="numpy")
def truth_extras(st: np.ndarray, par: np.ndarray, ist: np.ndarray, out: np.ndarray) -> None:
    """Truth that is not a state: NED acceleration, current sensor biases, IMU temperature.

    Writes out (N_TRUTH,): accel NED (m/s^2), gyro bias (rad/s), accel bias (m/s^2),
    mag bias (hard iron + residual + motor current, gauss), IMU temperature (deg C), baro bias (m).
    """
    x = st[X0:X1]
    dyn_p = par[PD0:PD1]
    if ist[I_ON_GROUND]:
        out[0:3] = 0.0
    else:
        a0, a1, a2 = dynamics.body_to_ned(x[Q0:Q1], st[F0], st[F0 + 1], st[F0 + 2])
        out[0], out[1], out[2] = a0, a1, a2 + dyn_p[dynamics.P_G]
    imu_p = par[PI0:PI1]
    temp = imu.imu_temperature_c(ist[I_STEP] * par[P_DT], imu_p)
    imu.imu_bias(st[IMU0:IMU1], imu_p, temp, out[3:6], out[6:9])
    mag_p = par[PM0:PM1]
    current = st[BAT0 + battery.S_MOTOR_CURRENT]
    for i in range(3):
        out[9 + i] = st[MAG0 + 9 + i] + st[MAG0 + 12 + i] + mag_p[mag.P_KI] * current * mag_p[2 + i]
    out[TRUTH_TEMP] = temp
    out[TRUTH_BARO_BIAS] = st[BARO0 + baro.S_OFFSET] + st[BARO0 + baro.S_DRIFT]


def _kernel_fingerprint() -> str:
    """Hash of the world's kernel sources.

    Numba's cache only notices changes to the file a function lives in, not to
    the kernels it calls in other files; naming the cached `run` after this hash
    makes an edit to any of them recompile it instead of running stale code.
    """
    root = Path(__file__).parent
    kernels = ("engine.py", "dynamics.py", "wind.py", "battery.py")
    files = [root / name for name in kernels] + sorted((root / "sensors").glob("*.py"))
    return hashlib.sha1(b"".join(f.read_bytes() for f in files)).hexdigest()[:12]


_run.__qualname__ = f"run_{_kernel_fingerprint()}"
run = numba.njit(cache=True)(_run)
