"""The scaled standard form every method solves, built once per problem.

v = u / dT_max for the free (non-failed) pairs; A = W_tau B_free D / tau_ref, so that
J(v) = ||A v - b||^2 + ||w (v - v_pref)||^2 with b = W_tau (tau - B_failed u_failed) / tau_ref,
and power sum c~_i v_i^2 <= P~ with c~ = c dT_max^2 / P_max, P~ = 1 - P_failed / P_max.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radopt.allocation.problem import AllocationProblem
from radopt.errors import InputError


@dataclass(frozen=True)
class ScaledProblem:
    """Scaled data (all O(1)) and the maps back to physical units."""

    problem: AllocationProblem
    free: np.ndarray
    fixed: np.ndarray
    u_fixed_K: np.ndarray
    scale_K: np.ndarray
    tau_ref_Nm: float
    A: np.ndarray
    w2: np.ndarray
    v_pref: np.ndarray
    c: np.ndarray
    power_budget: float
    tau_fixed_Nm: np.ndarray
    tau_gain: np.ndarray  # W_tau / tau_ref, 1/(N m)

    @property
    def m(self) -> int:
        """Number of free variables."""
        return self.free.size

    def hessian(self, mu: float = 0.0) -> np.ndarray:
        """H of 0.5 v'Hv + f'v, including mu times the power term."""
        return 2.0 * (self.A.T @ self.A + np.diag(self.w2 + mu * self.c))

    def rhs(self, tau_Nm: np.ndarray) -> np.ndarray:
        """Scaled torque target b."""
        return (tau_Nm - self.tau_fixed_Nm) * self.tau_gain

    def linear(self, b: np.ndarray) -> np.ndarray:
        """f of 0.5 v'Hv + f'v for target b."""
        return -2.0 * (self.A.T @ b + self.w2 * self.v_pref)

    def bounds(self, u_prev_K: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Scaled lower and upper bounds from the box and, with u_prev_K, the rate limit."""
        lo = -np.ones(self.m)
        hi = np.ones(self.m)
        p = self.problem
        if u_prev_K is not None and p.rate_limit_K_per_s is not None:
            step = (p.rate_limit_K_per_s * p.dt_s)[self.free] / self.scale_K
            prev = np.asarray(u_prev_K, dtype=float)[self.free] / self.scale_K
            lo = np.maximum(lo, prev - step)
            hi = np.minimum(hi, prev + step)
            # A previous command beyond the box (e.g. a new, smaller limit) leaves lo > hi;
            # the box wins and the rate limit gives way.
            bad = lo > hi
            lo[bad] = np.clip(prev[bad], -1.0, 1.0)
            hi[bad] = lo[bad]
        return lo, hi

    def objective(self, v: np.ndarray, b: np.ndarray) -> float:
        """J(v) in scaled units."""
        r = self.A @ v - b
        d = v - self.v_pref
        return float(r @ r + self.w2 @ (d * d))

    def power_scaled(self, v: np.ndarray) -> float:
        """sum c~ v^2 (1.0 = the power limit after failed pairs)."""
        return float(self.c @ (v * v))

    def u_from_v(self, v: np.ndarray) -> np.ndarray:
        """Physical u (n,) K from the free scaled variables."""
        u = np.empty(self.problem.n)
        u[self.fixed] = self.u_fixed_K
        u[self.free] = v * self.scale_K
        return u


def scale_problem(p: AllocationProblem) -> ScaledProblem:
    """Build the scaled form of p (done once; only b and the bounds change per solve)."""
    n = p.n
    fixed = np.array([i for i, _ in p.failed], dtype=int)
    u_fixed = np.array([v for _, v in p.failed], dtype=float)
    free = np.setdiff1d(np.arange(n), fixed)
    D = p.dT_max_K[free]
    B_free = p.B_Nm_per_K[:, free]
    tau_fixed = p.B_Nm_per_K[:, fixed] @ u_fixed if fixed.size else np.zeros(3)
    WBD = (p.tau_weight[:, None] * B_free) * D[None, :]
    sv = np.linalg.svd(WBD, compute_uv=False)
    if sv[0] <= 0:
        raise InputError("the remaining pairs produce no torque (B is zero on free pairs)")
    tau_ref = float(sv[0])
    if p.has_power_limit:
        c = p.power_coeff_W_per_K2[free] * D**2 / p.power_max_W
        budget = 1.0 - float(p.power_coeff_W_per_K2[fixed] @ u_fixed**2) / p.power_max_W
        if budget <= 0:
            raise InputError(f"stuck pairs alone need the whole power budget ({p.power_max_W:g} W)")
    else:
        c = np.zeros(free.size)
        budget = np.inf
    return ScaledProblem(
        problem=p,
        free=free,
        fixed=fixed,
        u_fixed_K=u_fixed,
        scale_K=D,
        tau_ref_Nm=tau_ref,
        A=WBD / tau_ref,
        w2=(p.u_weight[free]) ** 2,
        v_pref=p.u_pref_K[free] / D,
        c=c,
        power_budget=budget,
        tau_fixed_Nm=tau_fixed,
        tau_gain=p.tau_weight / tau_ref,
    )
