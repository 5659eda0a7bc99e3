"""Zero-moment point on flat ground (z = 0) from contact wrenches.

For wrenches (f_i, tau_i) applied at points p_i, the moment about the world origin is
M = sum(tau_i + p_i x f_i); the ZMP r on z = 0 zeroes the horizontal moment about r, so
r_x = -M_y / F_z and r_y = M_x / F_z with F_z the total normal force.
"""

from __future__ import annotations

import numpy as np

MIN_NORMAL_FORCE_N = 1.0


def _cross_xy(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y components of p x f for stacked vectors (np.cross is slow on small arrays)."""
    return p[..., 1] * f[..., 2] - p[..., 2] * f[..., 1], p[..., 2] * f[..., 0] - p[..., 0] * f[..., 2]


def zmp_from_wrenches(points_m: np.ndarray, forces_n: np.ndarray, torques_nm: np.ndarray | None = None) -> np.ndarray | None:
    """ZMP (2,) of wrenches at ``points_m`` (k, 3); None when the total normal force is too small."""
    fz = float(forces_n[..., 2].sum())
    if fz < MIN_NORMAL_FORCE_N:
        return None
    mx, my = _cross_xy(points_m, forces_n)
    mx, my = float(mx.sum()), float(my.sum())
    if torques_nm is not None:
        mx += float(torques_nm[..., 0].sum())
        my += float(torques_nm[..., 1].sum())
    return np.array([-my / fz, mx / fz])


def zmp_from_point_forces(points_m: np.ndarray, forces_n: np.ndarray) -> np.ndarray | None:
    """ZMP of pure forces at points (e.g. the MPC's corner forces), shape (..., 3)."""
    return zmp_from_wrenches(points_m.reshape(-1, 3), forces_n.reshape(-1, 3))
