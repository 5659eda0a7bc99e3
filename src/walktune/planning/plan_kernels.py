"""Compiled (numba) kernels of the plan's lookups at the MPC's knot times (``WalkingPlan.contacts``,
``WalkingPlan.com_at``): which step placed each foot's contact, and the interpolated CoM references.

Why compiled: every MPC solve asks both at 12-13 times; as numpy expressions they are some 20 calls of about
2 us each (``benchmarks/bench_episode.py --layers``). Same indexing and arithmetic, bit-identical.
"""

from __future__ import annotations

import numba
import numpy as np

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def contacts_at(boundaries: np.ndarray, step_ids: np.ndarray, nominal_xy: np.ndarray, moved_xy: np.ndarray,
                initial_xy: np.ndarray, target_yaw: np.ndarray, times: np.ndarray):  # noqa: ANN201
    """In contact (n,), contact xy (n, 2), yaw (n,) and the placing step (n,), -1 for the initial stance, of a
    foot whose lift/land times are ``boundaries`` (sorted, two per step, ``step_ids`` its steps)."""
    n = times.size
    in_contact = np.empty(n, dtype=np.bool_)
    xy = np.empty((n, 2))
    yaw = np.empty(n)
    ids = np.empty(n, dtype=np.int64)
    for j in range(n):
        segment = np.searchsorted(boundaries, times[j], side="right")
        in_contact[j] = segment % 2 == 0
        step = step_ids[(segment - 1) // 2] if segment > 0 else -1
        ids[j] = step
        if step >= 0:
            xy[j, 0] = nominal_xy[step, 0] + moved_xy[step, 0]
            xy[j, 1] = nominal_xy[step, 1] + moved_xy[step, 1]
            yaw[j] = target_yaw[step]
        else:
            xy[j, 0], xy[j, 1] = initial_xy[0], initial_xy[1]
            yaw[j] = 0.0
    return in_contact, xy, yaw, ids


@numba.njit(cache=True, nogil=True)
def com_references_at(com_xy: np.ndarray, velocity_xy: np.ndarray, last_time_s: float, dt_s: float,
                      height_m: float, times: np.ndarray):  # noqa: ANN201
    """CoM positions (n, 3) at ``height_m`` and velocities (n, 3), linear between the samples ``dt_s`` apart."""
    n = times.size
    com = np.empty((n, 3))
    velocity = np.zeros((n, 3))
    for j in range(n):
        x = min(max(times[j], 0.0), last_time_s - 1e-9) / dt_s
        i = int(x)
        a = x - i
        for axis in range(2):
            com[j, axis] = (1 - a) * com_xy[i, axis] + a * com_xy[i + 1, axis]
            velocity[j, axis] = (1 - a) * velocity_xy[i, axis] + a * velocity_xy[i + 1, axis]
        com[j, 2] = height_m
    return com, velocity
