"""QP solver back-ends for the centroidal MPC: OSQP (default), PIQP, Clarabel, daqp.

All take ``QpData`` (min 1/2 x'Px + q'x, l <= Ax <= u, rows = [dynamics eq, friction, variable bounds]). OSQP and
PIQP keep one solver object and only update values (the pattern never changes); Clarabel and daqp are set up per
solve (Clarabel because zero-width bounds must become equalities, daqp because it is dense). The choice and the
figures behind it are in ``benchmarks/bench_mpc.py``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from walktune.control.centroidal_mpc import MpcSettings, QpData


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
    def __init__(self, settings: MpcSettings) -> None:
        self.settings = settings

    def reset(self) -> None:
        pass

    def solve(self, data: QpData) -> QpResult:  # pragma: no cover - interface
        raise NotImplementedError


class OsqpBackend(_Backend):
    """One OSQP object; ``update`` of q, l, u, Ax (and Px only when the cost matrix changed: skipping an
    unchanged Px saves about a fifth of the MPC time) + OSQP's own warm start.

    eps_rel = 0 on purpose: with a relative tolerance OSQP stops 30-70 N away from the optimum while reporting
    "solved" (cost-floors.md section 3).
    """

    def __init__(self, settings: MpcSettings) -> None:
        super().__init__(settings)
        self._solver = None

    def reset(self) -> None:
        self._solver = None

    def solve(self, data: QpData) -> QpResult:
        import osqp

        t0 = time.perf_counter()
        if self._solver is None:
            self._solver = osqp.OSQP()
            self._solver.setup(P=data.P, q=data.q, A=data.A, l=data.l, u=data.u, eps_abs=self.settings.eps_abs,
                               eps_rel=0.0, max_iter=self.settings.max_iterations, polishing=False, verbose=False,
                               warm_starting=True, check_termination=10)
            self._px = data.P.data.copy()
        elif np.array_equal(self._px, data.P.data):
            self._solver.update(q=data.q, l=data.l, u=data.u, Ax=data.A.data)
        else:
            self._px = data.P.data.copy()
            self._solver.update(q=data.q, l=data.l, u=data.u, Px=data.P.data, Ax=data.A.data)
        res = self._solver.solve(raise_error=False)
        status = str(res.info.status)
        ok = status == "solved" or (self.settings.accept_inaccurate and status == "solved inaccurate")
        ok = ok and _finite(res.x)
        if not ok:
            self._solver = None  # do not warm start from a failed iterate
        return QpResult(ok, np.array(res.x), status, int(res.info.iter), time.perf_counter() - t0,
                        float(res.info.obj_val))


class PiqpBackend(_Backend):
    """PIQP sparse interior point; equalities, friction rows and variable bounds passed separately."""

    def __init__(self, settings: MpcSettings) -> None:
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


def make_backend(settings: MpcSettings) -> _Backend:
    return {"osqp": OsqpBackend, "piqp": PiqpBackend, "clarabel": ClarabelBackend, "daqp": DaqpBackend}[
        settings.solver](settings)
