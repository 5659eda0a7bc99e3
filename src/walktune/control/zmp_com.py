"""ZMP-CoM controller (Choi et al.): the reference CoM velocity on the walking surface,

    xdot* = xdot_ref - K_zmp (r_zmp_ref - r_zmp) + K_com (x_ref - x),

with x the measured CoM and r_zmp the measured ZMP. The LIPM stability conditions are
K_com > omega and 0 < K_zmp < omega, omega = sqrt(g / z0). They are not enforced: the paper's
Table I box only partly satisfies them, and that is part of the tuning landscape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ZmpComGains:
    k_zmp_per_s: float
    k_com_per_s: float

    def satisfies_lipm(self, omega_per_s: float) -> bool:
        return self.k_com_per_s > omega_per_s and 0.0 < self.k_zmp_per_s < omega_per_s


def zmp_com_velocity(
    gains: ZmpComGains,
    com_ref_xy_m: np.ndarray,
    com_vel_ref_xy_mps: np.ndarray,
    zmp_ref_xy_m: np.ndarray,
    com_xy_m: np.ndarray,
    zmp_xy_m: np.ndarray,
) -> np.ndarray:
    """Reference CoM velocity (2,) in m/s. Each argument's first two entries are x and y (a 3-D CoM
    may be passed as it is); plain floats inside, as this runs every control tick."""
    (rx, ry), (vx, vy), (zrx, zry), (cx, cy), (zx, zy) = [
        np.asarray(v, dtype=float)[:2].tolist()
        for v in (com_ref_xy_m, com_vel_ref_xy_mps, zmp_ref_xy_m, com_xy_m, zmp_xy_m)]
    k_zmp, k_com = gains.k_zmp_per_s, gains.k_com_per_s
    return np.array([vx - k_zmp * (zrx - zx) + k_com * (rx - cx), vy - k_zmp * (zry - zy) + k_com * (ry - cy)])
