"""Compiled (numba) kernels of the centroidal estimator's two stages (``state_estimator``): the CoM-offset
fusion and the LIPM Kalman step, on the filter's memory array.

Why compiled: the filter is some 60 scalar operations a tick; as Python floats, with the calls and tuples
around them, it cost about 13 us, about 3 here (``benchmarks/bench_episode.py --layers``). The operations
and their order are the Python ones, so the results are the same to the bit.

Memory (10,): lagged commanded CoM (x, y), CoM offset (x, y), then the LIPM state rows c, c', p (x, y each);
``flags`` (3,): whether the lagged CoM, the offset and the LIPM state are set (0 before the first tick).
"""

from __future__ import annotations

import math

import numba
import numpy as np

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def _low_pass(memory: np.ndarray, flags: np.ndarray, which: int, x: float, y: float, blend: float) -> None:
    """First-order low-pass of (x, y) into memory[2 which], memory[2 which + 1]; its first input sets it."""
    i = 2 * which
    if flags[which] == 0:
        memory[i], memory[i + 1] = x, y
        flags[which] = 1
    else:
        memory[i], memory[i + 1] = memory[i] + blend * (x - memory[i]), memory[i + 1] + blend * (y - memory[i + 1])


@numba.njit(cache=True, nogil=True)
def fuse_commanded(memory: np.ndarray, flags: np.ndarray, measured_x: float, measured_y: float, commanded_x: float,
                   commanded_y: float, lag_blend: float, offset_blend: float):  # noqa: ANN201
    """Stage 1: the commanded CoM plus the low-passed offset of the measured one from the lagged commanded one."""
    _low_pass(memory, flags, 0, commanded_x, commanded_y, lag_blend)
    _low_pass(memory, flags, 1, measured_x - memory[0], measured_y - memory[1], offset_blend)
    return commanded_x + memory[2], commanded_y + memory[3]


@numba.njit(cache=True, nogil=True)
def lipm_step(memory: np.ndarray, flags: np.ndarray, transition: np.ndarray, gains_both: np.ndarray,
              gains_com: np.ndarray, com_x: float, com_y: float, has_zmp: bool, zmp_x: float, zmp_y: float,
              shift_x: float, shift_y: float) -> None:
    """Stage 2, both axes: predict over one period (the planned ZMP moved by the shift), correct with the CoM
    and, where ``has_zmp`` and finite, the ZMP. The first step starts from (com, 0, zmp or com)."""
    if flags[2] == 0:
        memory[4], memory[5] = com_x, com_y
        memory[6], memory[7] = 0.0, 0.0
        memory[8], memory[9] = (zmp_x, zmp_y) if has_zmp else (com_x, com_y)
        flags[2] = 1
    use_zmp = has_zmp and math.isfinite(zmp_x) and math.isfinite(zmp_y)
    k = gains_both if use_zmp else gains_com
    a00, a01, a02 = transition[0, 0], transition[0, 1], transition[0, 2]
    a10, a11, a12 = transition[1, 0], transition[1, 1], transition[1, 2]
    for axis in range(2):
        c, v, p = memory[4 + axis], memory[6 + axis], memory[8 + axis]
        pc = a00 * c + a01 * v + a02 * p
        pv = a10 * c + a11 * v + a12 * p
        pp = p + (shift_x if axis == 0 else shift_y)
        ec = (com_x if axis == 0 else com_y) - pc
        ep = (zmp_x if axis == 0 else zmp_y) - pp if use_zmp else 0.0
        memory[4 + axis] = pc + k[0, 0] * ec + k[0, 1] * ep  # CoM-only gains: zero ZMP column
        memory[6 + axis] = pv + k[1, 0] * ec + k[1, 1] * ep
        memory[8 + axis] = pp + k[2, 0] * ec + k[2, 1] * ep


@numba.njit(cache=True, nogil=True)
def estimate(memory: np.ndarray, flags: np.ndarray, transition: np.ndarray, gains_both: np.ndarray,
             gains_com: np.ndarray, raw_com: np.ndarray, has_zmp: bool, zmp: np.ndarray, anchor_x: float,
             anchor_y: float, has_commanded: bool, commanded: np.ndarray, shift_x: float, shift_y: float,
             vertical_velocity: float, lag_blend: float, offset_blend: float):  # noqa: ANN201
    """``LipmEstimator.update``'s numbers: the anchored raw CoM and ZMP through both stages; the estimated CoM
    (3,) (raw height), CoM velocity (3,) (``vertical_velocity``) and ZMP (2,), fresh arrays."""
    com_x, com_y = raw_com[0] + anchor_x, raw_com[1] + anchor_y
    zmp_x, zmp_y = (zmp[0] + anchor_x, zmp[1] + anchor_y) if has_zmp else (0.0, 0.0)
    if has_commanded:
        com_x, com_y = fuse_commanded(memory, flags, com_x, com_y, commanded[0], commanded[1], lag_blend,
                                      offset_blend)
    lipm_step(memory, flags, transition, gains_both, gains_com, com_x, com_y, has_zmp, zmp_x, zmp_y, shift_x,
              shift_y)
    com = np.empty(3)
    com[0], com[1], com[2] = memory[4], memory[5], raw_com[2]
    velocity = np.empty(3)
    velocity[0], velocity[1], velocity[2] = memory[6], memory[7], vertical_velocity
    zmp_out = np.empty(2)
    zmp_out[0], zmp_out[1] = memory[8], memory[9]
    return com, velocity, zmp_out
