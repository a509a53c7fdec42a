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

ATTAINABLE_REL_TOL = 1e-4
"""|B u - tau| / |tau| below which a torque counts as attained (the u-regularisation leaves
a relative error of order u_weight^2 = 1e-6 even for attainable torques)."""

ACTIVE_TOL = 1e-7


class Allocator(ABC):
    """An allocation method bound to one problem. Subclasses implement _solve_scaled."""

    name: str = "?"
    exact: bool = True
    handles_power: bool = True

    def __init__(self, problem: AllocationProblem) -> None:
        self.problem = problem
        self.sp: ScaledProblem = scale_problem(problem)
        self._box_bounds = self.sp.bounds(None)
        self._setup()

    def _setup(self) -> None:  # noqa: B027 - optional hook
        """Build solver objects once (override)."""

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
        """Allocate torque tau_Nm (3,), N m; u_prev_K (n,) for the rate limit."""
        t0 = time.perf_counter()
        tau = np.asarray(tau_Nm, dtype=float)
        if tau.shape != (3,):
            raise InputError(f"tau_Nm must have shape (3,), got {tau.shape}")
        if not math.isfinite(tau[0]) or not math.isfinite(tau[1]) or not math.isfinite(tau[2]):
            raise InputError(f"tau_Nm must be finite, got {tau.tolist()}")
        if u_prev_K is not None:
            u_prev_K = np.asarray(u_prev_K, dtype=float)
            if u_prev_K.shape != (self.problem.n,) or not np.all(np.isfinite(u_prev_K)):
                raise InputError(f"u_prev_K must be {self.problem.n} finite values")
        sp = self.sp
        lo, hi = sp.bounds(u_prev_K) if u_prev_K is not None else self._box_bounds
        try:
            v, b, status, iters = self._solve_tau(tau, lo, hi)
        except Exception:  # noqa: BLE001 - a backend failure is a result, not a crash
            v, b, status, iters = np.clip(np.zeros(sp.m), lo, hi), sp.rhs(tau), Status.FAILED, 0
        dt_us = (time.perf_counter() - t0) * 1e6
        if not np.all(np.isfinite(v)):
            v, status = np.clip(np.zeros(sp.m), lo, hi), Status.FAILED
        return self._result(tau, v, b, lo, hi, status, iters, dt_us)

    def solve_batch(self, taus_Nm) -> list[AllocationResult]:
        """Allocate many torques (k, 3), each from scratch except for warm starts."""
        taus = np.asarray(taus_Nm, dtype=float)
        if taus.ndim != 2 or taus.shape[1] != 3:
            raise InputError(f"taus_Nm must have shape (k, 3), got {taus.shape}")
        return [self.solve(t) for t in taus]

    def _result(self, tau, v, b, lo, hi, status, iters, dt_us) -> AllocationResult:
        sp, p = self.sp, self.problem
        u = sp.u_from_v(v)
        achieved = p.B_Nm_per_K @ u
        viol_box = float(np.max(np.maximum(0.0, np.maximum(lo - v, v - hi)), initial=0.0))
        pw_scaled = sp.power_scaled(v)
        viol_pow = max(0.0, pw_scaled - sp.power_budget) if p.has_power_limit else 0.0
        err = np.linalg.norm(achieved - tau)
        tnorm = np.linalg.norm(tau)
        attainable = bool(err <= ATTAINABLE_REL_TOL * tnorm or tnorm == 0)
        return AllocationResult(
            method=self.name,
            status=status,
            u_K=u,
            torque_cmd_Nm=tau,
            torque_Nm=achieved,
            objective=sp.objective(v, b),
            power_W=p.power_W(u),
            power_bound_W=p.power_bound_W(u),
            active_lower=tuple(int(i) for i in sp.free[v <= lo + ACTIVE_TOL]),
            active_upper=tuple(int(i) for i in sp.free[v >= hi - ACTIVE_TOL]),
            power_active=bool(p.has_power_limit and pw_scaled >= sp.power_budget * (1 - 1e-6)),
            iterations=int(iters),
            solve_time_us=dt_us,
            attainable=attainable,
            max_violation_rel=max(viol_box, viol_pow),
        )
