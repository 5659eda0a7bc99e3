"""Compiled (numba) kernels of the centroidal estimator's two stages (``state_estimator``): the CoM-offset
fusion and the LIPM Kalman step, on the filter's named state (``EstimatorState``) and constants
(``EstimatorConstants``).

Why compiled: the filter is some 60 scalar operations a tick; as Python floats, with the calls and tuples
around them, it cost about 13 us, about 3 here (``benchmarks/bench_episode.py --layers``). The operations
and their order are the Python ones, so the results are the same to the bit.

Why records of arrays: numba takes NamedTuples, whose fields are fixed; the arrays inside them are what the
kernels write in place between ticks (a flag is a 1-element array for the same reason).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np


class LowPass(NamedTuple):
    """A first-order low-pass of an (x, y) pair: its output, and whether its first input has set it yet."""

    xy: np.ndarray  # (2,)
    is_set: np.ndarray  # (1,) bool


class EstimatorState(NamedTuple):
    """What the estimator carries from one tick to the next (written in place by the kernels)."""

    lagged_commanded_com: LowPass  # stage 1: the commanded CoM behind the servos' first-order lag [m]
    com_offset: LowPass  # stage 1: the measured CoM minus the lagged commanded one, low-passed [m]
    lipm: np.ndarray  # (3, 2) stage 2: rows c [m], c' [m/s], p [m]; columns x, y
    lipm_is_set: np.ndarray  # (1,) bool

    @staticmethod
    def empty() -> EstimatorState:
        def low_pass() -> LowPass:
            return LowPass(np.zeros(2), np.zeros(1, dtype=np.bool_))

        return EstimatorState(low_pass(), low_pass(), np.zeros((3, 2)), np.zeros(1, dtype=np.bool_))


class EstimatorConstants(NamedTuple):
    """The stationary filters: the LIPM transition over one period, the Kalman gains of each sensor set, and
    the two low-passes' blends (dt / (time constant + dt))."""

    transition: np.ndarray  # (3, 3) of (c, c', p) with p held over the period
    gains_both: np.ndarray  # (3, 2): CoM and ZMP innovations
    gains_com: np.ndarray  # (3, 2): CoM innovation, zero ZMP column
    lag_blend: float  # stage 1: the servos' lag
    offset_blend: float  # stage 1: the CoM offset's time constant


# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def _low_pass(state: LowPass, x: float, y: float, blend: float) -> None:
    """First-order low-pass of (x, y) into ``state``; its first input sets it."""
    xy = state.xy
    if not state.is_set[0]:
        xy[0], xy[1] = x, y
        state.is_set[0] = True
    else:
        xy[0], xy[1] = xy[0] + blend * (x - xy[0]), xy[1] + blend * (y - xy[1])


@numba.njit(cache=True, nogil=True)
def fuse_commanded(state: EstimatorState, constants: EstimatorConstants, measured_x: float, measured_y: float,
                   commanded_x: float, commanded_y: float):  # noqa: ANN201
    """Stage 1: the commanded CoM plus the low-passed offset of the measured one from the lagged commanded one."""
    lagged, offset = state.lagged_commanded_com.xy, state.com_offset.xy
    _low_pass(state.lagged_commanded_com, commanded_x, commanded_y, constants.lag_blend)
    _low_pass(state.com_offset, measured_x - lagged[0], measured_y - lagged[1], constants.offset_blend)
    return commanded_x + offset[0], commanded_y + offset[1]


@numba.njit(cache=True, nogil=True)
def lipm_step(state: EstimatorState, constants: EstimatorConstants, com_x: float, com_y: float, has_zmp: bool,
              zmp_x: float, zmp_y: float, shift_x: float, shift_y: float) -> None:
    """Stage 2, both axes: predict over one period (the planned ZMP moved by the shift), correct with the CoM
    and, where ``has_zmp`` and finite, the ZMP. The first step starts from (com, 0, zmp or com)."""
    s = state.lipm
    if not state.lipm_is_set[0]:
        s[0, 0], s[0, 1] = com_x, com_y
        s[1, 0], s[1, 1] = 0.0, 0.0
        s[2, 0], s[2, 1] = (zmp_x, zmp_y) if has_zmp else (com_x, com_y)
        state.lipm_is_set[0] = True
    use_zmp = has_zmp and math.isfinite(zmp_x) and math.isfinite(zmp_y)
    k = constants.gains_both if use_zmp else constants.gains_com
    transition = constants.transition
    a00, a01, a02 = transition[0, 0], transition[0, 1], transition[0, 2]
    a10, a11, a12 = transition[1, 0], transition[1, 1], transition[1, 2]
    for axis in range(2):
        c, v, p = s[0, axis], s[1, axis], s[2, axis]
        pc = a00 * c + a01 * v + a02 * p
        pv = a10 * c + a11 * v + a12 * p
        pp = p + (shift_x if axis == 0 else shift_y)
        ec = (com_x if axis == 0 else com_y) - pc
        ep = (zmp_x if axis == 0 else zmp_y) - pp if use_zmp else 0.0
        s[0, axis] = pc + k[0, 0] * ec + k[0, 1] * ep  # CoM-only gains: zero ZMP column
        s[1, axis] = pv + k[1, 0] * ec + k[1, 1] * ep
        s[2, axis] = pp + k[2, 0] * ec + k[2, 1] * ep


@numba.njit(cache=True, nogil=True)
def estimate(state: EstimatorState, constants: EstimatorConstants, raw_com: np.ndarray, has_zmp: bool,
             zmp: np.ndarray, anchor_x: float, anchor_y: float, has_commanded: bool, commanded: np.ndarray,
             shift_x: float, shift_y: float, vertical_velocity: float):  # noqa: ANN201
    """``LipmEstimator.update``'s numbers: the anchored raw CoM and ZMP through both stages; the estimated CoM
    (3,) (raw height), CoM velocity (3,) (``vertical_velocity``) and ZMP (2,), fresh arrays."""
    com_x, com_y = raw_com[0] + anchor_x, raw_com[1] + anchor_y
    zmp_x, zmp_y = (zmp[0] + anchor_x, zmp[1] + anchor_y) if has_zmp else (0.0, 0.0)
    if has_commanded:
        com_x, com_y = fuse_commanded(state, constants, com_x, com_y, commanded[0], commanded[1])
    lipm_step(state, constants, com_x, com_y, has_zmp, zmp_x, zmp_y, shift_x, shift_y)
    s = state.lipm
    com = np.empty(3)
    com[0], com[1], com[2] = s[0, 0], s[0, 1], raw_com[2]
    velocity = np.empty(3)
    velocity[0], velocity[1], velocity[2] = s[1, 0], s[1, 1], vertical_velocity
    zmp_out = np.empty(2)
    zmp_out[0], zmp_out[1] = s[2, 0], s[2, 1]
    return com, velocity, zmp_out
