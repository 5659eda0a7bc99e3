"""Compiled (numba) kernel of the whole-body QP's per-tick assembly: task errors, rhs, Hessian, gradient.

Why compiled: at the QP's size (29 velocities, 9 task rows, four 3x3 rotations) each numpy call costs
about 1 us of interpreter and dispatch for a few dozen flops, and the assembly took some 40 such calls
per 10 ms tick, more than daqp's solve. One call here does the same arithmetic in about 5 us
(``benchmarks/bench_episode.py --layers``). Plain loops in place of BLAS: the sums run in index order,
so the last bits differ from numpy's products (the walks' figures were re-verified with this kernel).
``cache=True``: a process compiles once per machine (about 2 s), later processes load the cache.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np


class TaskScalars(NamedTuple):
    """The per-tick numbers of the assembly: the task gains [1/s], the torso height and its reference [m],
    and the posture coefficient (posture weight x posture gain)."""

    k_foot_linear_per_s: float
    k_foot_angular_per_s: float
    k_torso_height_per_s: float
    k_torso_angular_per_s: float
    torso_height_m: float
    torso_height_ref_m: float
    posture_coefficient: float

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def _rotation_error(target: np.ndarray, current: np.ndarray, out: np.ndarray, row: int) -> None:
    """Small-angle e with target ~= exp(e) current (world frame): the vee of the antisymmetric part of
    m = target current^T, m[a, b] = sum_k target[a, k] current[b, k] (``robot.stance.rotation_errors``)."""
    t, c = target, current
    m21 = t[2, 0] * c[1, 0] + t[2, 1] * c[1, 1] + t[2, 2] * c[1, 2]
    m12 = t[1, 0] * c[2, 0] + t[1, 1] * c[2, 1] + t[1, 2] * c[2, 2]
    m02 = t[0, 0] * c[2, 0] + t[0, 1] * c[2, 1] + t[0, 2] * c[2, 2]
    m20 = t[2, 0] * c[0, 0] + t[2, 1] * c[0, 1] + t[2, 2] * c[0, 2]
    m10 = t[1, 0] * c[0, 0] + t[1, 1] * c[0, 1] + t[1, 2] * c[0, 2]
    m01 = t[0, 0] * c[1, 0] + t[0, 1] * c[1, 1] + t[0, 2] * c[1, 2]
    out[row, 0] = 0.5 * (m21 - m12)
    out[row, 1] = 0.5 * (m02 - m20)
    out[row, 2] = 0.5 * (m10 - m01)


@numba.njit(cache=True, nogil=True)
def assemble(site_xmat: np.ndarray, site_xpos: np.ndarray, feet_sites: np.ndarray, targets: np.ndarray,
             feet_position: np.ndarray, feet_velocity: np.ndarray, feet_angular: np.ndarray, torso: np.ndarray,
             pelvis: np.ndarray, a_task: np.ndarray, task_weight: np.ndarray, qpos: np.ndarray, joint_qpos: np.ndarray,
             posture: np.ndarray, joint_dofs: np.ndarray, hessian_diagonal: np.ndarray, scalars: TaskScalars,
             b_eq: np.ndarray, b_task: np.ndarray, hessian: np.ndarray, gradient: np.ndarray,
             errors: np.ndarray) -> None:
    """Fill rows 2-13 of ``b_eq`` (both feet: linear, angular), ``b_task`` (torso height, torso and pelvis
    rotation), the Hessian (nv, nv) and gradient (nv,) of the weighted tasks plus the posture task.

    ``targets`` (4, 3, 3): rotation targets of left foot, right foot, torso, pelvis; the feet's current
    rotations are the sites' ``site_xmat`` rows; ``scalars``: a ``TaskScalars``.
    ``errors`` (4, 3) receives the rotation errors."""
    k_linear, k_angular = scalars.k_foot_linear_per_s, scalars.k_foot_angular_per_s
    k_height, k_torso = scalars.k_torso_height_per_s, scalars.k_torso_angular_per_s
    height, height_ref, posture_coefficient = scalars.torso_height_m, scalars.torso_height_ref_m, scalars.posture_coefficient
    for foot in range(2):
        _rotation_error(targets[foot], site_xmat[feet_sites[foot]].reshape(3, 3), errors, foot)
    _rotation_error(targets[2], torso, errors, 2)
    _rotation_error(targets[3], pelvis, errors, 3)
    for foot in range(2):
        site = feet_sites[foot]
        for axis in range(3):
            b_eq[2 + 6 * foot + axis] = (feet_velocity[foot, axis]
                                         - k_linear * (site_xpos[site, axis] - feet_position[foot, axis]))
            b_eq[5 + 6 * foot + axis] = feet_angular[foot, axis] + k_angular * errors[foot, axis]
    # b_task holds minus the task velocities, so the gradient needs no extra negation
    b_task[2] = k_height * (height - height_ref)
    for axis in range(3):
        b_task[3 + axis] = (-k_torso) * errors[2, axis]
        b_task[6 + axis] = (-k_torso) * errors[3, axis]
    nv = hessian.shape[0]
    rows = a_task.shape[0]
    for i in range(nv):
        g = 0.0
        for k in range(rows):
            g += a_task[k, i] * task_weight[k] * b_task[k]
        gradient[i] = g
        for j in range(i, nv):
            h = 0.0
            for k in range(rows):
                h += a_task[k, i] * task_weight[k] * a_task[k, j]
            hessian[i, j] = h
            hessian[j, i] = h
        hessian[i, i] += hessian_diagonal[i]
    # posture task: velocity -K_s (q - q*) on the joints
    for j in range(joint_dofs.size):
        gradient[joint_dofs[j]] += posture_coefficient * (qpos[joint_qpos[j]] - posture[j])


@numba.njit(cache=True, nogil=True)
def joint_velocity_bounds(qpos: np.ndarray, joint_qpos: np.ndarray, joint_dofs: np.ndarray, lower_rad: np.ndarray,
                          upper_rad: np.ndarray, velocity_limit_radps: np.ndarray, rate_per_s: float,
                          upper: np.ndarray, lower: np.ndarray) -> None:
    """The joints' velocity bounds of one tick: the velocity limits, tightened near a position limit to a damper
    that lets the joint cover at most ``rate_per_s`` x dt of its remaining range per tick (``lower_rad`` and
    ``upper_rad``: the limits less their margin). A joint already past a limit may move back, not further."""
    for j in range(joint_dofs.size):
        q = qpos[joint_qpos[j]]
        limit = velocity_limit_radps[j]
        # both clipped to [-limit, limit], which keeps lo <= hi (upper_rad >= lower_rad)
        hi = min(limit, max(-limit, rate_per_s * (upper_rad[j] - q)))
        lo = max(-limit, min(limit, rate_per_s * (lower_rad[j] - q)))
        upper[joint_dofs[j]] = hi
        lower[joint_dofs[j]] = lo
