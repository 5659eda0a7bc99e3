"""Compiled (numba) kernels of a control tick's sensor readings: foot FT wrenches in world, the measured ZMP,
the leg-odometry CoM, and copies of the state the controller reads.

Why compiled: these are products and sums on 2- to 9-element arrays, where numpy's per-call cost (about
1 us) is most of the work; ``read_sensors`` replaces some 25 numpy calls and Python loops per tick
(``benchmarks/bench_episode.py --layers``). The ZMP is ``control.zmp.zmp_from_wrenches`` term for term; the
sensor-to-world rotation is written out instead of numpy's matrix product, so its last bits differ from it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def foot_wrenches_world(site_xmat: np.ndarray, sensordata: np.ndarray, ft_sites: np.ndarray,
                        ft_indices: np.ndarray):  # noqa: ANN201
    """Ground-reaction forces and torques (2, 3) each, world. ``ft_indices`` (12,): sensordata of left force,
    left torque, right force, right torque, in the sensor frame: the wrench the leg exerts on the foot, whose
    opposite is the ground reaction (the foot's small mass neglected)."""
    forces = np.empty((2, 3))
    torques = np.empty((2, 3))
    for foot in range(2):
        rotation = site_xmat[ft_sites[foot]]
        base = 6 * foot
        for axis in range(3):
            f = 0.0
            t = 0.0
            for k in range(3):
                f += rotation[3 * axis + k] * sensordata[ft_indices[base + k]]
                t += rotation[3 * axis + k] * sensordata[ft_indices[base + 3 + k]]
            forces[foot, axis] = -f
            torques[foot, axis] = -t
    return forces, torques


@numba.njit(cache=True, nogil=True)
def leg_odometry(site_xpos: np.ndarray, site_xmat: np.ndarray, foot_sites: np.ndarray, subtree_com: np.ndarray,
                 left_normal_force_n: float, right_normal_force_n: float, contact_threshold_n: float) -> np.ndarray:
    """``measurements.leg_odometry_com``: the whole-body CoM moved by the rigid motion that lays the loaded
    foot flat on the floor where it stands, two loaded feet blended by their normal forces."""
    com = np.empty(3)
    w_left, w_right = max(left_normal_force_n, 0.0), max(right_normal_force_n, 0.0)
    total = w_left + w_right
    cx, cy, cz = subtree_com[0, 0], subtree_com[0, 1], subtree_com[0, 2]
    if total < 2 * contact_threshold_n:
        com[0], com[1], com[2] = cx, cy, cz
        return com
    ox, oy, oz = 0.0, 0.0, 0.0
    for foot in range(2):
        weight = w_left if foot == 0 else w_right
        if weight <= 0.0:
            continue
        s = foot_sites[foot]
        px, py, pz = site_xpos[s, 0], site_xpos[s, 1], site_xpos[s, 2]
        r = site_xmat[s]
        dx, dy, dz = cx - px, cy - py, cz - pz
        lx = r[0] * dx + r[3] * dy + r[6] * dz  # the CoM in the foot's frame
        ly = r[1] * dx + r[4] * dy + r[7] * dz
        lz = r[2] * dx + r[5] * dy + r[8] * dz
        yaw = math.atan2(r[3], r[0])
        c, sn = math.cos(yaw), math.sin(yaw)
        w = weight / total  # T_flat * T_foot^-1 applied to the CoM
        ox += w * (c * lx - sn * ly + px)
        oy += w * (sn * lx + c * ly + py)
        oz += w * lz
    com[0], com[1], com[2] = ox, oy, oz
    return com


@numba.njit(cache=True, nogil=True)
def read_sensors(site_xpos: np.ndarray, site_xmat: np.ndarray, sensordata: np.ndarray, ft_sites: np.ndarray,
                 ft_indices: np.ndarray, foot_sites: np.ndarray, subtree_com: np.ndarray, xmat: np.ndarray,
                 torso_body: int, pelvis_body: int, contact_threshold_n: float, min_zmp_force_n: float):  # noqa: ANN201
    """One tick's readings, all fresh arrays: ground-reaction forces (2, 3) of the feet (world), the
    leg-odometry CoM (3,), the ZMP (2,) of the loaded feet's wrenches and whether there is one (a foot
    above ``contact_threshold_n``, a total normal force of at least ``min_zmp_force_n``), the rotations
    (2, 3, 3) of the torso and the pelvis, and the feet's xy (2, 2)."""
    forces, torques = foot_wrenches_world(site_xmat, sensordata, ft_sites, ft_indices)
    # ZMP of the loaded feet's wrenches at the sensor points (``control.zmp.zmp_from_wrenches``)
    fz = 0.0
    mx = 0.0
    my = 0.0
    any_loaded = False
    for foot in range(2):
        if forces[foot, 2] > contact_threshold_n:
            any_loaded = True
            s = ft_sites[foot]
            px, py, pz = site_xpos[s, 0], site_xpos[s, 1], site_xpos[s, 2]
            fx, fy, fzi = forces[foot, 0], forces[foot, 1], forces[foot, 2]
            fz += fzi
            mx += py * fzi - pz * fy
            my += pz * fx - px * fzi
            mx += torques[foot, 0]
            my += torques[foot, 1]
    zmp = np.empty(2)
    has_zmp = any_loaded and fz >= min_zmp_force_n
    if has_zmp:
        zmp[0] = -my / fz
        zmp[1] = mx / fz
    com = leg_odometry(site_xpos, site_xmat, foot_sites, subtree_com, forces[0, 2], forces[1, 2], contact_threshold_n)
    rotations = np.empty((2, 3, 3))
    for k in range(9):
        rotations[0, k // 3, k % 3] = xmat[torso_body, k]
        rotations[1, k // 3, k % 3] = xmat[pelvis_body, k]
    feet_xy = np.empty((2, 2))
    for foot in range(2):
        feet_xy[foot, 0] = site_xpos[foot_sites[foot], 0]
        feet_xy[foot, 1] = site_xpos[foot_sites[foot], 1]
    return forces, com, zmp, has_zmp, rotations, feet_xy
