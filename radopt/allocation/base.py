"""Base class of allocators: set up once per problem, then solve(tau, u_prev) many times."""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod

import numpy as np

from radopt.allocation.problem import AllocationProblem
from radopt.allocation.result import AllocationResult, Status
from radopt.allocation.scaled import ScaledProblem, scale_problem
from radopt.errors import InputError
from radopt.status import SolveStatus, worst

ATTAINABLE_REL_TOL = 1e-4
"""|B u - tau| / |tau| below which a torque counts as attained (the u-regularisation leaves
a relative error of order u_weight^2 = 1e-6 even for attainable torques)."""

ACTIVE_TOL = 1e-7

SMALL_TARGET = 1.0
"""Scaled-target magnitude |b| up to which a small request is scaled up before solving and
the solution scaled back (exact where the problem is homogeneous: no preferred command,
zero strictly inside the bounds, no limit active at the scaled-up request). Solvers with
absolute tolerances (OSQP 1e-11, Clarabel 1e-10, HiGHS dropping coefficients below 1e-9)
otherwise return poor or zero allocations for torques below about 1e-12 N m."""

SCALE_UP_USE = 0.5
"""Share of each bound (and of the power budget) the unconstrained optimum of a scaled-up
request may use, so that no limit is active at it."""

TORQUE_MAX_REL = 1e9
"""Largest accepted |tau| as a multiple of tau_ref (the largest singular value of
B diag(dT_max), about the largest torque the pairs can make): a larger request is a units
error, and its scaled target overflows the objective."""


class Allocator(ABC):
    """An allocation method bound to one problem. Subclasses implement _solve_scaled."""

    name: str = "?"
    exact: bool = True
    handles_power: bool = True
    scale_small: bool = False  # solve small requests scaled up (solvers with absolute tolerances)

    def __init__(self, problem: AllocationProblem) -> None:
        self.problem = problem
        self.sp: ScaledProblem = scale_problem(problem)
        self._box_bounds = self.sp.bounds(None)
        # of the solve under way: worst native status, its text, the method that produced u
        self._seen, self._message, self._solved_by = SolveStatus.OPTIMAL, "", self.name
        sp = self.sp
        self._tau_max = TORQUE_MAX_REL * sp.tau_ref_Nm
        self._rate_limited = problem.rate_limit_K_per_s is not None
        self._all_free = sp.fixed.size == 0
        # unconstrained optimum v = P b (the small-request shortcut of scale_small backends)
        self._P_free = (
            np.linalg.solve(sp.A.T @ sp.A + np.diag(sp.w2), sp.A.T) if self.scale_small else None
        )
        self._setup()

    def _setup(self) -> None:  # noqa: B027 - optional hook
        """Build solver objects once (override)."""

    def _note(self, native: SolveStatus, text: str) -> None:
        """Record a native solve's mapped status (and its text if not optimal) for this solve."""
        self._seen = worst(self._seen, native)
        if native is not SolveStatus.OPTIMAL and not self._message:
            self._message = f"{self.name}: {text}"

    def _searched(self, ok: bool) -> SolveStatus:
        """Status after a multiplier search (ok from it) over the native solves it noted."""
        if ok:  # a failed inner solve late in the search leaves the feasible bracket end
            return self._seen if self._seen.usable else SolveStatus.INACCURATE
        return self._seen if not self._seen.usable else SolveStatus.FAILED

    @abstractmethod
    def _solve_scaled(
        self, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> tuple[np.ndarray, Status, int]:
        """Return scaled v, status and iterations for target b and bounds lo <= v <= hi."""

    def _solve_tau(self, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """(v, b, status, iterations) from the physical torque; backends may fuse the steps."""
        b = self.sp.rhs(tau)
        v, status, iters = self._solve_scaled(b, lo, hi)
        return v, b, status, iters

    def solve(self, tau_Nm, u_prev_K=None) -> AllocationResult:
        """Allocate torque tau_Nm (3,), N m; u_prev_K (n,) for the rate limit.

        The result's u_K, status and times are set here; its extras (achieved torque, true
        power, active sets, ...) are computed from this solve's data on first read.
        """
        t0 = time.perf_counter()
        tau = np.array(tau_Nm, dtype=float)  # an own copy: the result reads it later
        if tau.shape != (3,):
            raise InputError(f"tau_Nm must have shape (3,), got {tau.shape}")
        t_max = self._tau_max
        x, y, z = tau.tolist()
        if not (abs(x) <= t_max and abs(y) <= t_max and abs(z) <= t_max):  # NaN fails too
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
                raise InputError(f"tau_Nm must be finite, got {tau.tolist()}")
            raise InputError(
                f"tau_Nm {tau.tolist()} is absurd: above {t_max:.3g} N m ({TORQUE_MAX_REL:g} "
                f"times the largest torque the pairs can make, {self.sp.tau_ref_Nm:.3g} N m)"
            )
        sp = self.sp
        if u_prev_K is not None:
            u_prev_K = np.asarray(u_prev_K, dtype=float)
            if u_prev_K.shape != (self.problem.n,) or not np.isfinite(u_prev_K).all():
                raise InputError(f"u_prev_K must be {self.problem.n} finite values")
            lo, hi = sp.bounds(u_prev_K) if self._rate_limited else self._box_bounds
        else:
            lo, hi = self._box_bounds
        self._seen, self._message, self._solved_by = SolveStatus.OPTIMAL, "", self.name
        try:
            v, b, status, iters = self._solve_scaled_up(tau, lo, hi)
        except Exception as exc:  # noqa: BLE001 - a backend failure is a result, not a crash
            v, b, status, iters = np.clip(np.zeros(sp.m), lo, hi), sp.rhs(tau), Status.FAILED, 0
            self._message = f"{self.name}: {type(exc).__name__}: {exc}"
        dt_us = (time.perf_counter() - t0) * 1e6
        if not np.isfinite(v).all():
            v, status = np.clip(np.zeros(sp.m), lo, hi), Status.FAILED
            self._message = self._message or f"{self.name}: non-finite solution"
        return self._result(tau, v, b, lo, hi, status, iters, dt_us)

    def _solve_scaled_up(self, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """_solve_tau, except for a small request whose unconstrained optimum lies well inside.

        With v_pref = 0 and lo < 0 < hi the problem is homogeneous. If the unconstrained
        optimum vu = P b of a small request (|b| < SMALL_TARGET) stays within SCALE_UP_USE of
        every bound and of the power budget even scaled up to |b| = SMALL_TARGET, no limit is
        active: vu is the optimum (the unconstrained minimum of a convex objective, feasible),
        and it is returned with 0 iterations. A backend with absolute tolerances would return
        the same vu only after a solve of the request scaled up by that factor (below about
        1e-12 N m its own answer to the request as given is poor). Otherwise the request is
        solved as given.
        """
        if not self.scale_small:
            return self._solve_tau(tau, lo, hi)
        sp = self.sp
        b = sp.rhs(tau)
        nb = float(np.linalg.norm(b))
        if not (0.0 < nb < SMALL_TARGET) or np.any(sp.v_pref) or np.any(lo >= 0) or np.any(hi <= 0):
            return self._solve_tau(tau, lo, hi)
        # largest k <= SMALL_TARGET / |b| that keeps the unconstrained optimum k P b well inside
        vu = self._P_free @ b
        use = float(np.max(np.where(vu > 0, vu / hi, vu / lo)))
        k = SMALL_TARGET / nb
        if use > 0:
            k = min(k, SCALE_UP_USE / use)
        pw = float(sp.c @ (vu * vu))
        if pw > 0 and np.isfinite(sp.power_budget):
            k = min(k, float(np.sqrt(SCALE_UP_USE * sp.power_budget / pw)))
        if not k > 1.0:
            return self._solve_tau(tau, lo, hi)
        return vu, b, Status.OPTIMAL, 0

    def _result(self, tau, v, b, lo, hi, status, iters, dt_us) -> AllocationResult:
        sp = self.sp
        u = v * sp.scale_K if self._all_free else sp.u_from_v(v)  # = sp.u_from_v(v)
        return AllocationResult.deferred(
            _SolveData(sp, tau, v, b, lo, hi),
            self.name,
            status,
            u,
            tau,
            int(iters),
            dt_us,
            self._message,
            self._solved_by,
        )


class _SolveData:
    """One solve's data, from which its result computes the extras on first read."""

    __slots__ = ("b", "hi", "lo", "sp", "tau", "v")

    def __init__(self, sp: ScaledProblem, tau, v, b, lo, hi) -> None:
        self.sp, self.tau, self.v, self.b, self.lo, self.hi = sp, tau, v, b, lo, hi

    def power_W(self) -> float:
        """True steady-state power (the problem's model, else the quadratic bound), W."""
        return self.sp.problem.power_W(self.sp.u_from_v(self.v))

    def extras(self) -> dict:
        """The result's EXTRAS fields (radopt.allocation.result), by name."""
        sp, p, v, lo, hi, tau = self.sp, self.sp.problem, self.v, self.lo, self.hi, self.tau
        u = sp.u_from_v(v)
        achieved = p.B_Nm_per_K @ u
        viol_box = float(np.max(np.maximum(0.0, np.maximum(lo - v, v - hi)), initial=0.0))
        pw_scaled = sp.power_scaled(v)
        viol_pow = max(0.0, pw_scaled - sp.power_budget) if p.has_power_limit else 0.0
        err = np.linalg.norm(achieved - tau)
        tnorm = np.linalg.norm(tau)
        return {
            "torque_Nm": achieved,
            "objective": sp.objective(v, self.b),
            "power_bound_W": p.power_bound_W(u),
            "active_lower": tuple(int(i) for i in sp.free[v <= lo + ACTIVE_TOL]),
            "active_upper": tuple(int(i) for i in sp.free[v >= hi - ACTIVE_TOL]),
            "power_active": bool(p.has_power_limit and pw_scaled >= sp.power_budget * (1 - 1e-6)),
            "attainable": bool(err <= ATTAINABLE_REL_TOL * tnorm or tnorm == 0),
            "max_violation_rel": max(viol_box, viol_pow),
        }
