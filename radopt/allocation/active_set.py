"""Weighted-least-squares allocation by a primal active-set method, written here.

Solves min ||A v - b||^2 + sum (w2 + mu c)_i v_i^2 - 2 w2 v_pref . v over lo <= v <= hi, the
scaled problem of radopt.allocation.scaled (the QCAT ``wls_alloc`` family of methods).
The Hessian is diagonal plus rank 3, so each equality-constrained step uses the Woodbury
identity and a 3x3 solve instead of factorising a 24x24 matrix. The working set of the last
solve warm-starts the next one, which is what a control loop needs.
"""

from __future__ import annotations

import numpy as np

from radopt.allocation.base import Allocator
from radopt.allocation.power_search import MAX_EVALS, POWER_REL_TOL, solve_with_power_limit
from radopt.allocation.result import Status
from radopt.status import SolveStatus

try:  # the compiled kernel is optional; the NumPy route below gives the same iterates
    from radopt.allocation._wls_kernel import wls_alloc as _kernel_alloc
    from radopt.allocation._wls_kernel import wls_box as _kernel
except ImportError:  # pragma: no cover - numba missing
    _kernel = _kernel_alloc = None

_FEAS_TOL = 1e-12
CRASH_DISTANCE2 = 0.05**2
"""Squared move of the scaled target beyond which the solve starts from the clipped
unconstrained optimum instead of the last working set (scaled torques are O(1))."""
_DUAL_TOL = 1e-12

FALLBACKS = ("daqp", "clarabel")
"""Exact backends, in order of preference, that solve a request the active set did not
(the first one installed is set up with the allocator)."""


def iteration_cap(m: int) -> int:
    """Iterations allowed to one box solve over m free pairs: 200, or 4 m beyond 50 pairs.

    From its start (warm working set or clipped unconstrained optimum) the method adds or
    releases one bound per iteration; on the split-pair problems of 24 to 192 pairs
    (radopt.allocation.compare.split_pairs_problem) one box solve took at most about m
    iterations, so 4 m leaves a wide margin and bounds the time a failure costs before the
    fallback.
    """
    return max(200, 4 * int(m))


class BoxWLS:
    """Primal active-set solver for the box-constrained WLS problem, warm-startable."""

    def __init__(
        self,
        A: np.ndarray,
        w2: np.ndarray,
        v_pref: np.ndarray,
        c: np.ndarray,
        max_iter: int | None = None,
    ) -> None:
        self.A, self.w2, self.c = A, w2, c
        self.pref_lin = w2 * v_pref
        self.m = A.shape[1]
        self.max_iter = iteration_cap(self.m) if max_iter is None else int(max_iter)
        # working set: 0 free, -1 at lower bound, +1 at upper bound
        self.ws = np.zeros(self.m, dtype=np.int64)
        self.A = np.ascontiguousarray(A)
        self._eye3 = np.eye(3)

    def _free_solve(self, F: np.ndarray, dg: np.ndarray, b: np.ndarray, v: np.ndarray):
        A = self.A
        AF = A[:, F]
        W = ~F
        bres = b - A[:, W] @ v[W] if W.any() else b
        r = AF.T @ bres + self.pref_lin[F]
        d = dg[F]
        Z = AF / d
        S = self._eye3 + Z @ AF.T
        return r / d - Z.T @ np.linalg.solve(S, Z @ r)

    def solve(self, mu: float, b: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """Return (v, converged, iterations); compiled kernel when numba is installed."""
        if _kernel is not None:
            dg = self.w2 + mu * self.c
            return _kernel(
                self.A, dg, b, self.pref_lin, lo, hi, self.ws, self.max_iter, _FEAS_TOL, _DUAL_TOL
            )
        return self.solve_numpy(mu, b, lo, hi)

    def solve_numpy(self, mu: float, b: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """Pure-NumPy route of the same algorithm (reference for the compiled kernel)."""
        dg = self.w2 + mu * self.c
        ws = self.ws.copy()
        # Start from the warm working set, made consistent with today's bounds.
        v = np.where(ws < 0, lo, np.where(ws > 0, hi, 0.0))
        v = np.clip(v, lo, hi)
        fixed_eq = lo >= hi
        ws[fixed_eq] = -1
        released = -1  # as in the kernel: a release blocked at once at zero step is a cycle
        for it in range(1, self.max_iter + 1):
            F = ws == 0
            if F.any():
                vF = self._free_solve(F, dg, b, v)
                cur = v[F]
                lo_F, hi_F = lo[F], hi[F]
                if np.all(vF >= lo_F - _FEAS_TOL) and np.all(vF <= hi_F + _FEAS_TOL):
                    v[F] = np.clip(vF, lo_F, hi_F)
                else:
                    # step from the feasible current point towards vF until a bound blocks
                    dv = vF - cur
                    with np.errstate(divide="ignore", invalid="ignore"):
                        t = np.where(
                            dv < 0, (lo_F - cur) / dv, np.where(dv > 0, (hi_F - cur) / dv, np.inf)
                        )
                    k = int(np.argmin(t))
                    alpha = min(max(t[k], 0.0), 1.0)
                    idx = int(np.flatnonzero(F)[k])
                    if idx == released and alpha == 0.0:
                        self.ws = ws
                        return v, False, it
                    released = -1
                    v[F] = np.clip(cur + alpha * dv, lo_F, hi_F)
                    ws[idx] = -1 if dv[k] < 0 else 1
                    v[idx] = lo[idx] if dv[k] < 0 else hi[idx]
                    continue
            g = self.A.T @ (self.A @ v - b) + dg * v - self.pref_lin
            # multipliers of active bounds: at lower need g >= 0, at upper need g <= 0
            lam = np.where(ws < 0, g, np.where(ws > 0, -g, np.inf))
            lam[fixed_eq] = np.inf
            k = int(np.argmin(lam))
            if lam[k] >= -_DUAL_TOL * (1.0 + np.abs(g).max()):
                self.ws = ws
                return v, True, it
            ws[k] = 0
            released = k
        self.ws = ws
        return v, False, self.max_iter


class ActiveSetAllocator(Allocator):
    """Exact WLS allocator: own active set, power limit by multiplier search.

    A request it does not solve (no convergence within iteration_cap per box solve, or a
    detected cycle) is solved again by the first installed backend of FALLBACKS; the result
    then says so (``solved_by`` names the backend, ``message`` why).
    """

    name = "active-set"

    def _setup(self) -> None:
        sp = self.sp
        self.qp = BoxWLS(sp.A, sp.w2, sp.v_pref, sp.c)
        self._b_prev = np.zeros(3)
        # set up now, so that a fallback costs only its solve
        self._exact: Allocator | None = self._set_up_fallback()
        # Load (or compile) the numba kernel now, so the first solve_time_us is a solve time;
        # a zero target leaves the working set empty and b_prev at zero, as set above.
        self._solve_tau(np.zeros(3), -np.ones(sp.m), np.ones(sp.m))

    def _solve_tau(self, tau, lo, hi):
        """Fused path: target scaling, start choice and solve in one compiled call."""
        if _kernel_alloc is None:
            v, b, status, it = super()._solve_tau(tau, lo, hi)
        else:
            sp, qp = self.sp, self.qp
            v, ok, it, b = _kernel_alloc(
                qp.A,
                sp.w2,
                qp.pref_lin,
                sp.c,
                sp.power_budget,
                tau,
                sp.tau_fixed_Nm,
                sp.tau_gain,
                self._b_prev,
                lo,
                hi,
                qp.ws,
                qp.max_iter,
                _FEAS_TOL,
                _DUAL_TOL,
                POWER_REL_TOL,
                MAX_EVALS,
                CRASH_DISTANCE2,
            )
            status = Status.OPTIMAL if ok else Status.FAILED
        if status is Status.OPTIMAL:
            return v, b, status, it
        return self._fall_back(tau, lo, hi, v, b, it)

    def fallback(self) -> Allocator | None:
        """The exact backend that takes over a request this method did not solve (or None)."""
        return self._exact

    def _set_up_fallback(self) -> Allocator | None:
        from importlib import import_module

        backends = {"daqp": "DaqpAllocator", "clarabel": "ClarabelAllocator"}
        for name in FALLBACKS:  # modules imported only as far as needed (scipy.sparse, ...)
            try:
                module = import_module(f"radopt.allocation.{name}_backend")
                return getattr(module, backends[name])(self.problem)
            except ImportError:
                continue
        return None

    def _fall_back(self, tau, lo, hi, v, b, it):
        why = (
            f"{self.name}: no convergence after {it} iterations (a cycle, or the cap of "
            f"{self.qp.max_iter} per box solve)"
        )
        ex = self.fallback()
        if ex is None:
            self._message = f"{why}; no exact fallback installed ({', '.join(FALLBACKS)})"
            return v, b, Status.FAILED, it
        ex._seen, ex._message = SolveStatus.OPTIMAL, ""
        v, b, status, it_ex = ex._solve_tau(tau, lo, hi)
        self._solved_by = ex.name
        self._message = f"{why}; solved by {ex.name}" + (f": {ex._message}" if ex._message else "")
        # warm-start the next request from the exact solution's bounds, not the failed set
        if np.all(np.isfinite(v)):
            tol = 1e-9 * (hi - lo)
            self.qp.ws[:] = np.where(v <= lo + tol, -1, np.where(v >= hi - tol, 1, 0))
        return v, b, status, it + it_ex

    def _solve_scaled(self, b, lo, hi):
        """NumPy route (no numba): the same iteration and multiplier search in Python."""
        sp, qp = self.sp, self.qp
        v, ok, it = solve_with_power_limit(qp.solve, b, lo, hi, sp.c, sp.power_budget)
        return v, (Status.OPTIMAL if ok else Status.FAILED), it
