"""Nonlinear reference for the centroidal MPC: same cost, constraints and variables as ``CentroidalQp``, but the
lever arm (p_i + delta - c_k) x f_i is kept exact (casadi Opti + IPOPT/MUMPS). For tests and benchmarks only: it
costs tens of milliseconds a solve, against a few for the QP.

The cost is literally the QP's x'Hx + h'x (both problems live in the same scaled variables) and the linear rows
(CoM and velocity dynamics, friction, bounds) are the QP's rows; only the 3 angular-momentum rows per knot differ.
The proximal pull of W_f targets the same forces as the QP's (the QP's linearisation point), so with the same
inputs the two differ only by the linearisation error.
"""

from __future__ import annotations

import time

import numpy as np

from walktune.control.centroidal_mpc import (
    CentroidalMPC,
    CentroidalQp,
    CentroidalState,
    ContactSchedule,
    MpcFailure,
    MpcSettings,
    MpcSolution,
    MpcWeights,
)


def solve_nlp(qp: CentroidalQp, state: CentroidalState, com_reference_m: np.ndarray,
              com_velocity_reference_mps: np.ndarray, schedule: ContactSchedule, u_prev: np.ndarray | None,
              c_bar: np.ndarray, f_bar: np.ndarray, delta_bar: np.ndarray, initial_guess: np.ndarray | None = None,
              tolerance: float = 1e-8) -> MpcSolution:
    """Solve the exact-lever-arm problem; linearisation point arguments only set the W_f proximal target (and
    nothing else), so results are comparable to the QP built from the same point. Raises MpcFailure."""
    import casadi as ca

    t0 = time.perf_counter()
    n, dt = qp.n, qp.dt
    c_ref = np.asarray(com_reference_m, float)
    v_ref = np.asarray(com_velocity_reference_mps, float)
    L_ref = np.zeros((n + 1, 3))
    x0 = state.as_vector()
    data = qp.build(x0, c_ref, v_ref, L_ref, schedule, u_prev, c_bar, f_bar, delta_bar)
    P = data.P.toarray()
    H = 0.5 * (P + np.triu(P, 1).T)  # 1/2 x'Px = x'Hx
    A = data.A.tocsr()
    keep = np.ones(qp.n_rows, bool)
    for k in range(n):
        keep[9 * k + 6: 9 * k + 9] = False  # angular-momentum rows replaced below
    A_lin = A[keep]

    opti = ca.Opti()
    x = opti.variable(qp.n_vars)
    opti.minimize(ca.mtimes([x.T, ca.DM(H), x]) + ca.dot(ca.DM(data.q), x))
    lo, hi = data.l[keep], data.u[keep]
    eq = np.isclose(lo, hi, rtol=0, atol=1e-12)
    Ax = ca.mtimes(ca.DM(A_lin), x)
    idx_eq = np.flatnonzero(eq)
    idx_up = np.flatnonzero(~eq & np.isfinite(hi))
    idx_lo = np.flatnonzero(~eq & np.isfinite(lo))
    opti.subject_to(Ax[idx_eq.tolist()] == lo[idx_eq])
    opti.subject_to(Ax[idx_up.tolist()] <= hi[idx_up])
    opti.subject_to(Ax[idx_lo.tolist()] >= lo[idx_lo])

    corners = qp.corner_positions(schedule)  # nominal, (N,2,4,3)
    adj = schedule.adjustable
    delta = [ca.vertcat(x[qp.delta_index(f, 0)], x[qp.delta_index(f, 1)], 0) * qp.d_foot for f in range(2)]
    L_prev = ca.DM(x0[6:])
    for k in range(n):
        c_k = ca.DM(x0[:3]) if k == 0 else ca.DM(c_ref[k]) + qp.d_nom * x[[qp.s_index(k, j) for j in range(3)]]
        torque = ca.DM.zeros(3)
        for f in range(2):
            if not schedule.active[k, f]:
                continue
            for c in range(4):
                force = qp.f_nom * x[[qp.u_index(k, f, c, a) for a in range(3)]]
                lever = ca.DM(corners[k, f, c]) - c_k + (delta[f] if adj[k, f] else 0)
                torque += ca.cross(lever, force)
        L_next = ca.DM(L_ref[k + 1]) + qp.L_nom * x[[qp.s_index(k + 1, 6 + j) for j in range(3)]]
        opti.subject_to(L_next == L_prev + dt * torque)
        L_prev = L_next

    if initial_guess is not None:
        opti.set_initial(x, initial_guess)
    opti.solver("ipopt", {"expand": True, "print_time": False},
                {"print_level": 0, "linear_solver": "mumps", "tol": tolerance, "max_iter": 500, "sb": "yes"})
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        raise MpcFailure("NLP reference not solved", str(opti.stats().get("return_status", exc))) from None
    xv = np.array(sol.value(x)).reshape(-1)
    forces, states, offsets = qp.unpack(xv, x0, c_ref, v_ref, L_ref, schedule.active)
    offsets = offsets * adj.any(axis=0)[:, None]
    stats = opti.stats()
    elapsed = time.perf_counter() - t0
    return MpcSolution(forces, states[:, :3], states[:, 3:6], states[:, 6:], offsets,
                       qp.corner_positions(schedule, offsets), elapsed, elapsed, int(stats.get("iter_count", -1)),
                       str(stats.get("return_status", "")), float(sol.value(opti.f)))


def compare_qp_nlp(mass_kg: float, corner_offsets_m: np.ndarray, settings: MpcSettings, weights: MpcWeights,
                   problems: list) -> str:
    """Replay ``problems`` [(state, c_ref, v_ref, schedule, previous_force)] on a QP MPC (so its linearisation point
    is the receding-horizon one), then solve the last with both and report the differences."""
    mpc = CentroidalMPC(mass_kg, corner_offsets_m, settings, weights)
    for state, c_ref, v_ref, schedule, previous in problems[:-1]:
        mpc.solve(state, c_ref, v_ref, schedule, previous)
    state, c_ref, v_ref, schedule, previous = problems[-1]
    c_bar, f_bar, delta_bar = mpc.linearisation_point(state, c_ref, schedule)
    u_prev = None
    if previous is not None:
        u_prev = np.asarray(previous).reshape(-1) / mpc.qp.f_nom
    elif mpc._previous is not None:
        u_prev = mpc._previous.forces_n[0].reshape(-1) / mpc.qp.f_nom
    qp_sol = mpc.solve(state, c_ref, v_ref, schedule, previous)
    guess = mpc.qp.pack_guess(qp_sol.forces_n, np.column_stack([qp_sol.com_m, qp_sol.com_velocity_mps,
                                                                qp_sol.angular_momentum]),
                              qp_sol.foothold_offset_m, c_ref, v_ref, np.zeros_like(c_ref))
    nlp_sol = solve_nlp(mpc.qp, state, c_ref, v_ref, schedule, u_prev, c_bar, f_bar, delta_bar, guess)
    df = np.abs(qp_sol.forces_n[0].sum(axis=1) - nlp_sol.forces_n[0].sum(axis=1)).max(axis=1)
    dc = np.abs(qp_sol.com_m - nlp_sol.com_m).max()
    dL = np.abs(qp_sol.angular_momentum - nlp_sol.angular_momentum).max()
    dp = np.abs(qp_sol.foothold_offset_m - nlp_sol.foothold_offset_m).max()
    return (f"knot-0 foot force diff L {df[0]:6.3f} N, R {df[1]:6.3f} N | CoM pred diff {1e3 * dc:6.3f} mm | "
            f"L diff {dL:6.4f} | offset diff {1e3 * dp:5.2f} mm | cost QP {qp_sol.objective:9.3f} NLP "
            f"{nlp_sol.objective:9.3f} | NLP {1e3 * nlp_sol.solve_time_s:5.0f} ms, {nlp_sol.iterations} it")
