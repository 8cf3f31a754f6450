"""Named state indices, defined once (docs/estimator.md section 0 and 2).

The nominal state ``x`` is always the paper's 16-vector (seed eq. 2)::

    x = [p_ned_m(3), v_ned_mps(3), q_wxyz(4), b_accel_mps2(3), b_gyro_rad_s(3)]

The covariance factor ``S`` lives in an *error* space whose layout depends on
the attitude mode:

- ``additive16``: the paper's literal vector, error = x - x_hat (16 rows);
- ``error15``: multiplicative attitude error, q_true = q_hat (x) Exp(dtheta),
  dtheta a body-frame rotation vector (15 rows).

Filter code indexes through these names only.
"""

from __future__ import annotations

# Nominal 16-state.
POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
BA = slice(10, 13)
BG = slice(13, 16)
N_STATES = 16

# Integer offsets of the same blocks (numba kernels take starts, not slices).
I_POS = 0
I_VEL = 3
I_QUAT = 6
I_BA = 10
I_BG = 13

# Error state of the error15 mode.
E_POS = slice(0, 3)
E_VEL = slice(3, 6)
E_ATT = slice(6, 9)
E_BA = slice(9, 12)
E_BG = slice(12, 15)
N_ERR15 = 15
IE_ATT = 6
IE_BA = 9
IE_BG = 12

# Process noise of the augmented time update: [n_accel(3), n_gyro(3)].
NOISE_ACCEL = slice(0, 3)
NOISE_GYRO = slice(3, 6)
N_NOISE = 6

# Attitude modes (integers so the compiled kernels can branch on them).
MODE_ERROR15 = 0
MODE_ADDITIVE16 = 1
ATTITUDE_MODES = {"error15": MODE_ERROR15, "additive16": MODE_ADDITIVE16}


def n_err(mode: int) -> int:
    """Rows of the covariance factor for an attitude mode."""
    return N_ERR15 if mode == MODE_ERROR15 else N_STATES


def err_blocks(mode: int) -> dict[str, slice]:
    """Error-space slices for pos/vel/att/ba/bg in an attitude mode.

    In additive16 the attitude block is the 4 quaternion components.
    """
    if mode == MODE_ERROR15:
        return {"pos": E_POS, "vel": E_VEL, "att": E_ATT, "ba": E_BA, "bg": E_BG}
    return {"pos": POS, "vel": VEL, "att": QUAT, "ba": BA, "bg": BG}
