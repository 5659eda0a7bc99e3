"""QP solver back-ends for the centroidal MPC: OSQP (default), PIQP, Clarabel, daqp.

All take ``QpData`` (min 1/2 x'Px + q'x, l <= Ax <= u, rows = [dynamics eq, friction, variable bounds]). OSQP and
PIQP keep one solver object and only update values (the pattern never changes); Clarabel and daqp are set up per
solve (Clarabel because zero-width bounds must become equalities, daqp because it is dense). The choice and the
figures behind it are in ``benchmarks/bench_mpc.py``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from walktune.control.centroidal_mpc_kernels import twin_row_values


class QpSolverOptions(Protocol):
    """What a back-end reads of the MPC's settings (``centroidal_mpc.QpSolverOptions`` has these fields)."""

    solver: str
    eps_abs: float
    max_iterations: int
    accept_inaccurate: bool
    osqp_scaling_iterations: int


@dataclass
class QpData:
    """min 1/2 x'Px + q'x  s.t.  l <= A x <= u. Rows: [dynamics (eq), friction, variable bounds]. P upper triangle.

    ``shift_x`` / ``shift_y`` turn the previous solve's primal / dual vector into a warm start for this one:
    ``x_prev[shift_x]`` is the previous plan moved one knot earlier, its last knot repeated (what a solve one
    sampling period later expects)."""

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    l: np.ndarray
    u: np.ndarray
    n_eq: int
    n_friction: int
    n_vars: int
    shift_x: np.ndarray | None = None
    shift_y: np.ndarray | None = None


@dataclass(frozen=True)
class QpResult:
    ok: bool
    x: np.ndarray
    status: str
    iterations: int
    solve_time_s: float
    objective: float


def _finite(x) -> bool:
    return x is not None and bool(np.all(np.isfinite(x)))


class _Backend:
    def __init__(self, settings: QpSolverOptions) -> None:
        self.settings = settings

    def reset(self) -> None:
        pass

    def solve(self, data: QpData) -> QpResult:  # pragma: no cover - interface
        raise NotImplementedError


class OsqpBackend(_Backend):
    """One OSQP object, values updated in place, warm-started from the previous solution shifted one knot.

    Two things keep each solve cheap (``benchmarks/bench_mpc_osqp.py`` replays a walk's QPs through
    both, each alone and neither: together about 25 % less time per solve, same forces to 0.01 N):

    * **Constraint types never change.** OSQP gives equality rows (l == u) a 1000x larger penalty and
      refactorises its KKT matrix whenever a row switches type; here the zero force of a foot in the air
      (l = u = 0 on its bound row) would switch rows at every contact change, a second factorisation on
      top of the one new lever arms already cost. So each variable-bound row gets a twin equality row
      whose coefficient is 1 while the bound pins the variable and 0 otherwise, and the bound row itself
      is widened by 1 around a pinned value. Same feasible set; the types stay put.
    * **Shifted warm start** (``QpData.shift_x/shift_y``): about a quarter fewer iterations than
      OSQP's own unshifted warm start. Px is passed only when the cost matrix changed.

    eps_rel = 0 on purpose: with a relative tolerance OSQP stops 30-70 N away from the optimum while reporting
    "solved" (cost-floors.md section 3). The duality-gap test (OSQP 1.x) is off: the primal and dual residuals
    at eps_abs already bound the forces (replaying a walk's 200 QPs: 41.4 instead of 43.9 iterations per solve,
    knot-0 forces within 0.09 N of those with the test on).
    """

    def __init__(self, settings: QpSolverOptions, fixed_types: bool = True, shifted_warm_start: bool = True) -> None:
        """The two flags exist for ``benchmarks/bench_mpc_osqp.py``; both on is the product."""
        super().__init__(settings)
        self.fixed_types = fixed_types
        self.shifted_warm_start = shifted_warm_start
        self._solver = None
        self._core = None
        self._previous = None

    def reset(self) -> None:
        self._solver = None
        self._core = None
        self._previous = None

    def _augment(self, data: QpData) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        """A, l, u with the twin rows of the variable bounds (see the class docstring)."""
        if not self.fixed_types:
            self._ax = data.A.data
            return data.A, data.l, data.u
        b0 = data.n_eq + data.n_friction
        if self._solver is None:
            bounds = data.A[b0:].tocsr()
            if np.any(np.diff(bounds.indptr) != 1):
                raise AssertionError("variable-bound rows must have one entry each")
            twins = sp.csr_matrix((np.ones(bounds.nnz), bounds.indices, bounds.indptr), shape=bounds.shape)
            augmented = sp.vstack([data.A, twins], format="csc")
            augmented.sort_indices()
            # where each entry of A and of the twin rows lands in the augmented CSC data
            index = augmented.copy()
            index.data = np.arange(index.nnz, dtype=float)
            self._from_a = index[: data.A.shape[0]].tocsc()
            self._from_a.sort_indices()
            self._from_a = self._from_a.data.astype(np.int64)
            twin_index = index[data.A.shape[0]:].tocsr()
            self._twin_slots = twin_index.data.astype(np.int64)  # one per twin row, in row order
            self._bound_coefficients = bounds.data.copy()
            self._ax = np.empty(augmented.nnz)
            self._augmented = augmented
            # a twin row's dual shifts with its bound row
            self._twin_shift_y = (None if data.shift_y is None else
                                  np.concatenate([data.shift_y, data.shift_y[b0:] - b0 + data.A.shape[0]]))
        rows = self._augmented.shape[0]
        lower, upper = np.empty(rows), np.empty(rows)
        twin_row_values(data.l, data.u, b0, data.A.data, self._from_a, self._twin_slots, self._bound_coefficients,
                        self._ax, lower, upper)
        return self._augmented, lower, upper

    def solve(self, data: QpData) -> QpResult:
        import osqp

        t0 = time.perf_counter()
        A, lower, upper = self._augment(data)
        if self._solver is None:
            A.data = self._ax
            self._solver = osqp.OSQP()
            self._solver.setup(P=data.P, q=data.q, A=A, l=lower, u=upper, eps_abs=self.settings.eps_abs,
                               eps_rel=0.0, max_iter=self.settings.max_iterations, polishing=False, verbose=False,
                               warm_starting=True, check_termination=10, check_dualgap=False,
                               scaling=int(self.settings.osqp_scaling_iterations))
            self._px = data.P.data.copy()
            self._core = _osqp_core(self._solver)
        else:
            px = None
            if not np.array_equal(self._px, data.P.data):
                self._px = px = data.P.data.copy()
            warm = None
            if (self.shifted_warm_start and self._previous is not None and data.shift_x is not None
                    and data.shift_y is not None):
                x, y = self._previous
                warm = (x[data.shift_x], y[self._twin_shift_y if self.fixed_types else data.shift_y])
            core = self._core
            if core is None:  # the public interface
                if px is None:
                    self._solver.update(q=data.q, l=lower, u=upper, Ax=self._ax)
                else:
                    self._solver.update(q=data.q, l=lower, u=upper, Px=px, Ax=self._ax)
                if warm is not None:
                    self._solver.warm_start(x=warm[0], y=warm[1])
            else:  # what ``OSQP.update`` and ``warm_start`` do, without their bookkeeping for derivatives
                core.update_data_vec(q=data.q, l=np.maximum(lower, -_OSQP_INFINITY),
                                     u=np.minimum(upper, _OSQP_INFINITY))
                core.update_data_mat(P_x=px, P_i=None, A_x=self._ax, A_i=None)
                if warm is not None:
                    core.warm_start(warm[0], warm[1])
        if self._core is None:
            res = self._solver.solve(raise_error=False)
            info, x, y = res.info, res.x, res.y
        else:
            self._core.solve()
            info, solution = self._core.info, self._core.solution
            x, y = solution.x, solution.y
        status = str(info.status)
        ok = status == "solved" or (self.settings.accept_inaccurate and status == "solved inaccurate")
        ok = ok and _finite(x)
        if ok:
            self._previous = (np.array(x), np.array(y))
        else:
            self.reset()  # do not warm start from a failed iterate
        return QpResult(ok, np.array(x), status, int(info.iter), time.perf_counter() - t0, float(info.obj_val))


_OSQP_INFINITY = 1e30  # OSQP_INFTY: what ``OSQP.update`` clips the bounds to


def _osqp_core(solver):  # noqa: ANN001, ANN202
    """The compiled solver object inside ``osqp.OSQP`` (osqp 1.x), or None where it is not there: updating and
    solving through it directly skips the wrapper's per-call bookkeeping (a results namespace of every info
    field, copies kept for derivatives: about 0.1 ms a solve, 5 % of the MPC), same numbers."""
    core = getattr(solver, "_solver", None)
    needed = ("update_data_vec", "update_data_mat", "warm_start", "solve", "info", "solution")
    if core is None or not all(hasattr(core, name) for name in needed) or solver.constant("OSQP_INFTY") != _OSQP_INFINITY:
        return None
    return core


class PiqpBackend(_Backend):
    """PIQP sparse interior point; equalities, friction rows and variable bounds passed separately."""

    def __init__(self, settings: QpSolverOptions) -> None:
        super().__init__(settings)
        self._solver = None
        self._perm_eq = self._perm_g = None

    def reset(self) -> None:
        self._solver = None

    def _split(self, data: QpData):
        if self._perm_eq is None:
            idx = data.A.copy()
            idx.data = np.arange(1, idx.nnz + 1, dtype=float)
            a_eq = idx[: data.n_eq]
            g = idx[data.n_eq: data.n_eq + data.n_friction]
            self._perm_eq, self._a_eq = a_eq.data.astype(np.int64) - 1, a_eq.astype(float)
            self._perm_g, self._g = g.data.astype(np.int64) - 1, g.astype(float)
            self._var_rows = data.A[data.n_eq + data.n_friction:].tocsr().indices  # bound row -> variable
        self._a_eq.data = data.A.data[self._perm_eq]
        self._g.data = data.A.data[self._perm_g]
        x_l = np.full(data.n_vars, -np.inf)
        x_u = np.full(data.n_vars, np.inf)
        b0 = data.n_eq + data.n_friction
        x_l[self._var_rows] = data.l[b0:]
        x_u[self._var_rows] = data.u[b0:]
        g0, g1 = data.n_eq, data.n_eq + data.n_friction
        return self._a_eq, data.l[: data.n_eq], self._g, data.l[g0:g1], data.u[g0:g1], x_l, x_u

    def solve(self, data: QpData) -> QpResult:
        import piqp

        t0 = time.perf_counter()
        a_eq, b, g, h_l, h_u, x_l, x_u = self._split(data)
        if self._solver is None:
            self._solver = piqp.SparseSolver()
            self._solver.settings.verbose = False
            self._solver.settings.eps_abs = 1e-7
            self._solver.settings.eps_rel = 1e-8
            self._solver.settings.max_iter = min(self.settings.max_iterations, 200)
            self._solver.setup(data.P, data.q, a_eq, b, g, h_l, h_u, x_l, x_u)
        else:
            self._solver.update(P=data.P, c=data.q, A=a_eq, b=b, G=g, h_l=h_l, h_u=h_u, x_l=x_l, x_u=x_u)
        status = self._solver.solve()
        res = self._solver.result
        ok = status == piqp.PIQP_SOLVED or (self.settings.accept_inaccurate and status == piqp.PIQP_MAX_ITER_REACHED)
        ok = ok and _finite(res.x)
        if not ok:
            self._solver = None
        return QpResult(ok, np.array(res.x), str(status).split(".")[-1], int(res.info.iter),
                        time.perf_counter() - t0, float(res.info.primal_obj))


class ClarabelBackend(_Backend):
    """Clarabel, new solver each call; bounds with l == u become equalities (interior points need slack room)."""

    def solve(self, data: QpData) -> QpResult:
        import clarabel

        t0 = time.perf_counter()
        A = data.A.tocsr()
        eq = np.isclose(data.l, data.u, rtol=0.0, atol=1e-12)
        upper = ~eq & np.isfinite(data.u)
        lower = ~eq & np.isfinite(data.l)
        blocks = sp.vstack([A[eq], A[upper], -A[lower]], format="csc")
        rhs = np.concatenate([data.u[eq], data.u[upper], -data.l[lower]])
        cones = [clarabel.ZeroConeT(int(eq.sum())), clarabel.NonnegativeConeT(int(upper.sum() + lower.sum()))]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_iter = min(self.settings.max_iterations, 200)
        solver = clarabel.DefaultSolver(data.P, data.q, blocks, rhs, cones, settings)
        sol = solver.solve()
        status = str(sol.status)
        x = np.array(sol.x)
        ok = status in ("Solved",) or (self.settings.accept_inaccurate and status == "AlmostSolved")
        ok = ok and _finite(x)
        return QpResult(ok, x, status, int(sol.iterations), time.perf_counter() - t0, float(sol.obj_val))


class DaqpBackend(_Backend):
    """daqp dense dual active set on the sparse (uncondensed) problem; equalities via sense 5."""

    def solve(self, data: QpData) -> QpResult:
        import daqp

        t0 = time.perf_counter()
        P = data.P.toarray()
        H = P + np.triu(P, 1).T
        b0 = data.n_eq + data.n_friction
        var_rows = data.A[b0:].tocsr().indices
        A = data.A[:b0].toarray()
        lo = np.full(data.n_vars, -1e30)
        hi = np.full(data.n_vars, 1e30)
        lo[var_rows], hi[var_rows] = data.l[b0:], data.u[b0:]
        blower = np.concatenate([lo, np.maximum(data.l[:b0], -1e30)])
        bupper = np.concatenate([hi, np.minimum(data.u[:b0], 1e30)])
        sense = np.zeros(blower.size, dtype=np.int32)
        sense[data.n_vars: data.n_vars + data.n_eq] = 5
        sense[: data.n_vars][lo == hi] = 5
        x, fval, exitflag, info = daqp.solve(H, data.q, A, bupper, blower, sense, iter_limit=5000)
        ok = exitflag >= 1 and _finite(x)
        return QpResult(ok, np.array(x), f"exitflag {exitflag}", int(info["iterations"]), time.perf_counter() - t0,
                        float(fval))


BACKENDS: dict[str, type[_Backend]] = {"osqp": OsqpBackend, "piqp": PiqpBackend, "clarabel": ClarabelBackend,
                                       "daqp": DaqpBackend}


def make_backend(settings: QpSolverOptions) -> _Backend:
    return BACKENDS[settings.solver](settings)
