"""Zero-moment point on flat ground (z = 0) from contact wrenches.

For wrenches (f_i, tau_i) applied at points p_i, the moment about the world origin is
M = sum(tau_i + p_i x f_i); the ZMP r on z = 0 zeroes the horizontal moment about r, so
r_x = -M_y / F_z and r_y = M_x / F_z with F_z the total normal force.
"""

from __future__ import annotations

import numpy as np

MIN_NORMAL_FORCE_N = 1.0


def zmp_from_wrenches(points_m: np.ndarray, forces_n: np.ndarray, torques_nm: np.ndarray | None = None,
                      loaded: np.ndarray | tuple[bool, ...] | None = None) -> np.ndarray | None:
    """ZMP (2,) of wrenches at ``points_m`` (k, 3); None when the total normal force is too small.

    ``loaded`` (k,) bool keeps only some of the wrenches (e.g. the feet that carry load). Plain Python
    arithmetic on the few rows: numpy's per-call overhead dominates at this size (it runs every tick);
    nested lists of rows are taken as they are."""
    points, forces, torques = (None if v is None else v if isinstance(v, list) else
                               np.asarray(v, dtype=float).reshape(-1, 3).tolist()
                               for v in (points_m, forces_n, torques_nm))
    keep = range(len(points)) if loaded is None else [i for i, flag in enumerate(loaded) if flag]
    fz = mx = my = 0.0
    for i in keep:
        (px, py, pz), (fx, fy, fzi) = points[i], forces[i]
        fz += fzi
        mx += py * fzi - pz * fy
        my += pz * fx - px * fzi
        if torques is not None:
            mx += torques[i][0]
            my += torques[i][1]
    if fz < MIN_NORMAL_FORCE_N:
        return None
    return np.array([-my / fz, mx / fz])


def zmp_from_point_forces(points_m: np.ndarray, forces_n: np.ndarray) -> np.ndarray | None:
    """ZMP of pure forces at points (e.g. the MPC's corner forces), shape (..., 3)."""
    return zmp_from_wrenches(points_m, forces_n)
