"""Compiled (numba) kernel of the centroidal MPC's per-solve QP values (``CentroidalQp.build``): the lever-arm,
CoM and foothold entries of the angular-momentum rows, the dynamics rhs, the bounds and the linear cost.

Why compiled: the values are some 35 numpy expressions on (12, 2, 4, 3)-sized arrays, each about 2-4 us of
interpreter and dispatch for a few hundred flops; one call does them in about 15 us
(``benchmarks/bench_episode.py --layers``). Same formulas as the module docstring of ``centroidal_mpc``;
the sums over corners and feet run in index order (numpy's reductions pair them), so the last bits differ.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np


class QpScales(NamedTuple):
    """The nominal magnitudes the QP's variables are scaled by (``CentroidalQp``), and two derived factors."""

    dt_s: float  # the MPC's knot spacing
    f_nom_n: float  # force per corner
    d_nom_m: float  # CoM offset from its reference
    v_nom_mps: float  # CoM velocity offset
    l_nom: float  # angular momentum offset, in [kg m^2/s]
    d_foot_m: float  # foothold offset
    fz_bound: float  # fz_max / f_nom: the scaled bound of a corner's normal force
    pull: float  # the proximal-pull coefficient of q: -2 w_force even_split_ratio / f_nom

# cache=True: numba keeps each compiled kernel in __pycache__ beside this file (the user's cache directory where
# that is read-only); its index is a pickle. Like Python's .pyc files, it is written by this installation for
# this source and checked against it; nothing read from a study, gains, task or model file goes through it.


@numba.njit(cache=True, nogil=True)
def qp_values(nominal_corners: np.ndarray, active: np.ndarray, adjustable: np.ndarray, c_bar: np.ndarray,
              f_bar: np.ndarray, delta_bar: np.ndarray, x0: np.ndarray, c_ref: np.ndarray, v_ref: np.ndarray,
              l_ref: np.ndarray, gravity: np.ndarray, off_source: np.ndarray, off_sign: np.ndarray,
              dl_source: np.ndarray, dl_sign: np.ndarray, scales: QpScales, lever_start: int, com_start: int,
              delta_start: int, foothold_box: np.ndarray, values: np.ndarray, lower: np.ndarray,
              upper: np.ndarray, q: np.ndarray) -> None:
    """Write the per-solve entries of A's values (``values``, COO order), the rows' bounds and q (without the
    link to the previous force).

    ``nominal_corners`` (N, 2, 4, 3) without foothold offsets (``delta_bar`` (2, 2) is added on the
    ``adjustable`` knots); ``off_*`` / ``dl_*``: the ``_skew_table`` of the lever and foothold entries;
    ``scales``: a ``QpScales``."""
    n = nominal_corners.shape[0]
    dt, f_nom, d_nom, v_nom, l_nom, d_foot = (scales.dt_s, scales.f_nom_n, scales.d_nom_m, scales.v_nom_mps,
                                              scales.l_nom, scales.d_foot_m)
    fz_bound, pull = scales.fz_bound, scales.pull
    any_adjustable = False
    for k in range(n):
        for foot in range(2):
            if adjustable[k, foot]:
                any_adjustable = True
    # lever arms (p - c_bar) of every corner, the footholds moved by delta_bar, as skew entries: order
    # (k, foot, corner, pair)
    corners = shifted_corners(nominal_corners, adjustable, delta_bar)
    lever_coefficient = -dt * f_nom / l_nom
    lever = np.empty(3)
    i = lever_start
    for k in range(n):
        for foot in range(2):
            for corner in range(4):
                for a in range(3):
                    lever[a] = corners[k, foot, corner, a] - c_bar[k, a]
                for pair in range(off_source.size):
                    values[i] = lever_coefficient * (lever[off_source[pair]] * off_sign[pair])
                    i += 1
    # the linearisation forces summed per foot and per knot
    foot_force = np.zeros((n, 2, 3))
    force_sum = np.zeros((n, 3))
    for k in range(n):
        for foot in range(2):
            for corner in range(4):
                for a in range(3):
                    foot_force[k, foot, a] += f_bar[k, foot, corner, a]
            for a in range(3):
                force_sum[k, a] += foot_force[k, foot, a]
                foot_force[k, foot, a] *= 1.0 * adjustable[k, foot]
    com_coefficient = -dt * d_nom / l_nom
    i = com_start
    for k in range(1, n):
        for pair in range(off_source.size):
            values[i] = com_coefficient * (force_sum[k, off_source[pair]] * off_sign[pair])
            i += 1
    delta_coefficient = dt * d_foot / l_nom
    i = delta_start
    for k in range(n):
        for foot in range(2):
            for pair in range(dl_source.size):
                values[i] = delta_coefficient * (foot_force[k, foot, dl_source[pair]] * dl_sign[pair])
                i += 1
    # rhs of the dynamics, in scaled units: rows (k, c | v | L)
    n_eq = 9 * n
    for k in range(n):
        r = 9 * k
        for a in range(3):
            value = (c_ref[k, a] + dt * v_ref[k, a] + 0.5 * dt * dt * gravity[a] - c_ref[k + 1, a]) / d_nom
            lower[r + a] = value
            value = (v_ref[k, a] + dt * gravity[a] - v_ref[k + 1, a]) / v_nom
            lower[r + 3 + a] = value
        arm = np.empty(3)
        for a in range(3):
            arm[a] = c_ref[k, a] - c_bar[k, a]
        correction = np.empty(3)
        correction[0] = force_sum[k, 1] * arm[2] - force_sum[k, 2] * arm[1]
        correction[1] = force_sum[k, 2] * arm[0] - force_sum[k, 0] * arm[2]
        correction[2] = force_sum[k, 0] * arm[1] - force_sum[k, 1] * arm[0]
        if any_adjustable:
            feet = np.empty((2, 3))
            for foot in range(2):  # foot_force x (delta, 0)
                fx, fy, fz = foot_force[k, foot, 0], foot_force[k, foot, 1], foot_force[k, foot, 2]
                dx, dy = delta_bar[foot, 0], delta_bar[foot, 1]
                feet[foot, 0] = fy * 0.0 - fz * dy
                feet[foot, 1] = fz * dx - fx * 0.0
                feet[foot, 2] = fx * dy - fy * dx
            for a in range(3):
                correction[a] += feet[0, a] + feet[1, a]
        for a in range(3):
            lower[r + 6 + a] = (l_ref[k, a] - l_ref[k + 1, a]) / l_nom + (dt / l_nom) * correction[a]
    # knot 0 starts at the measured state x0
    s0 = np.empty(9)
    for a in range(3):
        s0[a] = (x0[a] - c_ref[0, a]) / d_nom
        s0[3 + a] = (x0[3 + a] - v_ref[0, a]) / v_nom
        s0[6 + a] = (x0[6 + a] - l_ref[0, a]) / l_nom
    for a in range(3):
        lower[a] += s0[a] + (dt * v_nom / d_nom) * s0[3 + a]
    for j in range(3, 9):
        lower[j] += s0[j]
    for r in range(n_eq):
        upper[r] = lower[r]
    # friction pyramid rows: <= 0
    b0 = n_eq + 4 * 8 * n
    for r in range(n_eq, b0):
        lower[r] = -np.inf
        upper[r] = 0.0
    # fz bounds per (knot, foot, corner), then the foothold box of a foot with a landing in the horizon
    r = b0
    for k in range(n):
        for foot in range(2):
            bound = (1.0 * active[k, foot]) * fz_bound
            for corner in range(4):
                lower[r] = 0.0
                upper[r] = bound
                r += 1
    for foot in range(2):
        landing = False
        for k in range(n):
            if adjustable[k, foot]:
                landing = True
        for a in range(2):
            box = (1.0 * landing) * foothold_box[a] / d_foot
            upper[r] = box
            lower[r] = -box
            r += 1
    # proximal pull towards the linearisation forces
    i = 0
    for k in range(n):
        for foot in range(2):
            for corner in range(4):
                for a in range(3):
                    q[i] = pull * f_bar[k, foot, corner, a]
                    i += 1
    for j in range(i, q.size):
        q[j] = 0.0


@numba.njit(cache=True, nogil=True)
def linearisation_forces(active: np.ndarray, f_bar: np.ndarray, weak_force_n: float, weight_n: float) -> None:
    """``CentroidalMPC.linearisation_point``'s last step, in place on ``f_bar`` (N, 2, 4, 3): no force on a foot
    in the air; a foot in contact whose corners carry less than ``weak_force_n`` gets the weight split evenly over
    the corners in contact at that knot."""
    n = f_bar.shape[0]
    for k in range(n):
        in_contact = 0
        for foot in range(2):
            if active[k, foot]:
                in_contact += 1
        for foot in range(2):
            if not active[k, foot]:
                for corner in range(4):
                    for a in range(3):
                        f_bar[k, foot, corner, a] = 0.0
                continue
            fz = f_bar[k, foot, 0, 2]
            for corner in range(1, 4):
                fz += f_bar[k, foot, corner, 2]
            if fz < weak_force_n:
                even = weight_n / (max(in_contact, 1) * 4.0)
                for corner in range(4):
                    f_bar[k, foot, corner, 0] = 0.0
                    f_bar[k, foot, corner, 1] = 0.0
                    f_bar[k, foot, corner, 2] = even


@numba.njit(cache=True, nogil=True)
def twin_row_values(l: np.ndarray, u: np.ndarray, b0: int, a_data: np.ndarray, from_a: np.ndarray,
                    twin_slots: np.ndarray, bound_coefficients: np.ndarray, ax: np.ndarray, lower: np.ndarray,
                    upper: np.ndarray) -> None:
    """``OsqpBackend._augment``'s values: A's entries and the twin rows' (coefficient 1 where a bound pins its
    variable, else 0) into ``ax``; the bounds with each pinned bound row widened by 1 and the twin rows fixed
    at the pinned value (0 elsewhere) into ``lower`` and ``upper`` (rows of A, then the twins)."""
    for i in range(a_data.size):
        ax[from_a[i]] = a_data[i]
    for i in range(b0):
        lower[i] = l[i]
        upper[i] = u[i]
    m = l.size
    for j in range(m - b0):
        lo, hi = l[b0 + j], u[b0 + j]
        if lo == hi:
            ax[twin_slots[j]] = bound_coefficients[j]
            lower[b0 + j], upper[b0 + j] = lo - 1.0, hi + 1.0
            lower[m + j], upper[m + j] = lo, lo
        else:
            ax[twin_slots[j]] = bound_coefficients[j] * 0.0
            lower[b0 + j], upper[b0 + j] = lo, hi
            lower[m + j], upper[m + j] = 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def unpacked(x: np.ndarray, x0: np.ndarray, c_ref: np.ndarray, v_ref: np.ndarray, l_ref: np.ndarray,
             active: np.ndarray, scales: QpScales):  # noqa: ANN201
    """``CentroidalQp.unpack``: the solution vector in SI units, forces (N, 2, 4, 3) (zero on a foot in the
    air), states (N+1, 9) from x0, foothold offsets (2, 2). ``scales`` as in ``qp_values``."""
    n = active.shape[0]
    f_nom, d_nom, v_nom, l_nom, d_foot = scales.f_nom_n, scales.d_nom_m, scales.v_nom_mps, scales.l_nom, scales.d_foot_m
    forces = np.empty((n, 2, 4, 3))
    i = 0
    for k in range(n):
        for foot in range(2):
            on = 1.0 * active[k, foot]
            for corner in range(4):
                for a in range(3):
                    forces[k, foot, corner, a] = (x[i] * f_nom) * on
                    i += 1
    states = np.empty((n + 1, 9))
    for j in range(9):
        states[0, j] = x0[j]
    for k in range(n):
        for a in range(3):
            states[k + 1, a] = c_ref[k + 1, a] + d_nom * x[i + a]
            states[k + 1, 3 + a] = v_ref[k + 1, a] + v_nom * x[i + 3 + a]
            states[k + 1, 6 + a] = l_ref[k + 1, a] + l_nom * x[i + 6 + a]
        i += 9
    offsets = np.empty((2, 2))
    for foot in range(2):
        for a in range(2):
            offsets[foot, a] = x[i] * d_foot
            i += 1
    return forces, states, offsets



@numba.njit(cache=True, nogil=True)
def schedule_foot(active: np.ndarray, position: np.ndarray, yaw: np.ndarray, adjustable: np.ndarray, foot: int,
                  in_contact: np.ndarray, xy: np.ndarray, heading: np.ndarray, times: np.ndarray, landing: bool,
                  land_s: float, until_s: float, target_x: float, target_y: float) -> None:
    """Write ``foot``'s column of a contact schedule (``MpcLayer._schedule``): its contacts (``in_contact``, ``xy``,
    ``heading`` at the knots ``times``, from ``WalkingPlan.contacts``) and, with ``landing``, the knots after knot
    0 at which it stands on the landing at ``land_s`` and before ``until_s`` (its next lift; inf: none), the first
    contiguous run only: those are adjustable and placed at the target (the foothold offset moves them). The
    dozen numpy masks and assignments it replaces cost about 10 us a solve."""
    n = times.size
    started = False
    stopped = not landing
    for j in range(n):
        active[j, foot] = in_contact[j]
        yaw[j, foot] = heading[j]
        landed = False
        if not stopped and j > 0:
            if in_contact[j] and times[j] > land_s and times[j] < until_s:
                landed = True
                started = True
            elif started:
                stopped = True
        adjustable[j, foot] = landed
        if landed:
            position[j, foot, 0], position[j, foot, 1] = target_x, target_y
        else:
            position[j, foot, 0], position[j, foot, 1] = xy[j, 0], xy[j, 1]


@numba.njit(cache=True, nogil=True)
def nominal_corners(position: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray, offsets: np.ndarray
                    ) -> np.ndarray:
    """(N, 2, 4, 3) world corners of the soles at ``position`` (N, 2, 3) turned by the yaws (their cosines and sines
    (N, 2)), ``offsets`` (4, >= 2) in the sole's frame (``CentroidalQp._nominal_corners``; the same expressions as
    its numpy broadcasts, in the same order)."""
    n = position.shape[0]
    corners = np.empty((n, 2, 4, 3))
    for k in range(n):
        for foot in range(2):
            c, s = cos_yaw[k, foot], sin_yaw[k, foot]
            px, py, pz = position[k, foot, 0], position[k, foot, 1], position[k, foot, 2]
            for corner in range(4):
                ox, oy = offsets[corner, 0], offsets[corner, 1]
                corners[k, foot, corner, 0] = px + c * ox - s * oy
                corners[k, foot, corner, 1] = py + s * ox + c * oy
                corners[k, foot, corner, 2] = pz
    return corners


@numba.njit(cache=True, nogil=True)
def shifted_corners(nominal: np.ndarray, adjustable: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """A copy of the corners ``nominal`` (N, 2, 4, 3) with the foothold ``offsets`` (2, 2) added on the ``adjustable``
    (N, 2) knots (``CentroidalQp.corner_positions``: numpy's ``p + (adjustable * 1.0) * offset``, the same
    operations)."""
    corners = nominal.copy()
    n = nominal.shape[0]
    any_adjustable = False
    for k in range(n):
        for foot in range(2):
            if adjustable[k, foot]:
                any_adjustable = True
    if not any_adjustable:
        return corners
    for k in range(n):
        for foot in range(2):
            weight = 1.0 if adjustable[k, foot] else 0.0
            for corner in range(nominal.shape[2]):
                for axis in range(2):
                    corners[k, foot, corner, axis] = nominal[k, foot, corner, axis] + weight * offsets[foot, axis]
    return corners
