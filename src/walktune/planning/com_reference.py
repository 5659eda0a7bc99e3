"""CoM reference from the ZMP plan with the linear inverted pendulum, solved once over the whole walk.

min_c ||c - (z/g) c'' - p_ref||^2 + lambda ||c'''||^2 with the CoM pinned at rest at both ends:
a full-horizon preview controller in closed form (one sparse solve per axis, a few ms).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

JERK_WEIGHT = 1e-7
PIN_WEIGHT = 1e6


def lipm_com_reference(zmp_ref_m: np.ndarray, dt_s: float, com_height_m: float, gravity_mps2: float) -> np.ndarray:
    """(n, 2) CoM positions whose LIPM ZMP follows ``zmp_ref_m`` (n, 2) sampled every ``dt_s``."""
    n = zmp_ref_m.shape[0]
    identity = sp.identity(n, format="csr")
    d2 = sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(n, n), format="lil")
    d2[0, :] = 0
    d2[n - 1, :] = 0
    d2 = d2.tocsr() / dt_s**2
    d3 = sp.diags([-1.0, 3.0, -3.0, 1.0], [0, 1, 2, 3], shape=(n - 3, n), format="csr") / dt_s**3
    zmp_map = identity - (com_height_m / gravity_mps2) * d2
    pin = sp.lil_matrix((6, n))
    for row, (col, sign) in enumerate([(0, 1), (1, 1), (n - 1, 1), (n - 2, 1)]):
        pin[row, col] = sign
    pin = pin[:4].tocsr()
    lhs = (zmp_map.T @ zmp_map + JERK_WEIGHT * (d3.T @ d3) + PIN_WEIGHT * (pin.T @ pin)).tocsc()
    solve = spla.factorized(lhs)
    out = np.empty_like(zmp_ref_m)
    for axis in range(zmp_ref_m.shape[1]):
        p = zmp_ref_m[:, axis]
        pin_target = np.array([p[0], p[0], p[-1], p[-1]])
        out[:, axis] = solve(zmp_map.T @ p + PIN_WEIGHT * (pin.T @ pin_target))
    return out
