"""Compiled (numba) kernels of what the episode loop checks after each control tick: the fall test and the
tick's torque norm and CoM tracking error.

Why compiled: each is a handful of scalar reads from MuJoCo's arrays, where numpy indexing costs 0.1-1 us a
read; one call each replaces about 20 of them (``benchmarks/bench_episode.py --layers``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

FALL_NONE, FALL_BAD_STATE, FALL_NON_FINITE, FALL_BASE_LOW, FALL_TILTED, FALL_BODY_CONTACT = range(6)

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def fall_code(warning_counts: np.ndarray, bad_state_warnings: np.ndarray, qpos: np.ndarray, xmat: np.ndarray,
              pelvis_body: int, contact_geoms: np.ndarray, body_geom: np.ndarray, min_base_z: float,
              min_pelvis_zz: float):  # noqa: ANN201
    """(code, value): the first fall criterion that holds, in the order of the ``FALL_*`` codes (MuJoCo's
    bad-state warnings; a non-finite or too low base height, the value; the pelvis z axis's vertical component
    below ``min_pelvis_zz``, the value; a geom flagged in ``body_geom`` in a contact, its id)."""
    for w in bad_state_warnings:
        if warning_counts[w] != 0:
            return FALL_BAD_STATE, 0.0
    base_z = qpos[2]
    if not math.isfinite(base_z):
        return FALL_NON_FINITE, base_z
    if base_z < min_base_z:
        return FALL_BASE_LOW, base_z
    zz = xmat[pelvis_body, 8]
    if zz < min_pelvis_zz:
        return FALL_TILTED, zz
    for i in range(contact_geoms.shape[0]):
        for j in range(2):
            if body_geom[contact_geoms[i, j]]:
                return FALL_BODY_CONTACT, float(contact_geoms[i, j])
    return FALL_NONE, 0.0


@numba.njit(cache=True, nogil=True)
def tick_metrics(actuator_force: np.ndarray, subtree_com: np.ndarray, com_ref: np.ndarray, site_xpos: np.ndarray,
                 planned_site_xpos: np.ndarray, foot_sites: np.ndarray):  # noqa: ANN201
    """The actuator torques' 2-norm and the squared horizontal CoM tracking error relative to the feet: true
    CoM against planned, less the mean offset of the true feet from the planned ones (a heading drift of the
    whole walk does not count, a CoM that leaves its feet does)."""
    squares = 0.0
    for i in range(actuator_force.size):
        squares += actuator_force[i] * actuator_force[i]
    left, right = foot_sites[0], foot_sites[1]
    error_sq = 0.0
    for axis in range(2):
        drift = site_xpos[left, axis] + site_xpos[right, axis] - planned_site_xpos[left, axis] - planned_site_xpos[right, axis]
        error = subtree_com[0, axis] - com_ref[axis] - 0.5 * drift
        error_sq += error * error
    return math.sqrt(squares), error_sq
