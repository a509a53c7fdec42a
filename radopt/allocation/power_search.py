"""Exact power limit for box-QP solvers by a search on the power constraint's multiplier.

For mu >= 0 let v(mu) minimise J(v) + mu (sum c~ v^2 - P~) over the box. The power of v(mu)
falls monotonically with mu; by Lagrangian duality (Slater holds at v = 0) the constrained
optimum is v(mu*) with mu* = 0 if power(v(0)) <= P~, else the root of power(v(mu)) = P~.
The root is bracketed by doubling and found by a safeguarded secant in (log mu, log power);
the feasible end of the bracket is returned, so the power limit always holds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

BoxSolve = Callable[[float, np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, bool, int]]

POWER_REL_TOL = 1e-9
MAX_EVALS = 80


def solve_with_power_limit(
    box_solve: BoxSolve, b, lo, hi, c: np.ndarray, budget: float
) -> tuple[np.ndarray, bool, int]:
    """Return (v, ok, total inner iterations); box_solve(mu, b, lo, hi) -> (v, ok, iters)."""
    v0, ok, it = box_solve(0.0, b, lo, hi)
    total = it
    if not ok:
        return v0, False, total
    if not np.isfinite(budget) or c @ (v0 * v0) <= budget:
        return v0, True, total
    # Bracket: mu_lo infeasible, mu_hi feasible.
    mu_lo, p_lo = 0.0, c @ (v0 * v0)
    mu_hi, v_hi = 1.0, None
    for _ in range(60):
        v, ok, it = box_solve(mu_hi, b, lo, hi)
        total += it
        if not ok:
            return v0, False, total
        p = c @ (v * v)
        if p <= budget:
            v_hi, p_hi = v, p
            break
        mu_lo, p_lo = mu_hi, p
        mu_hi *= 8.0
    if v_hi is None:
        return v0, False, total
    for _ in range(MAX_EVALS):
        if p_hi >= budget * (1.0 - POWER_REL_TOL):
            break
        if mu_lo > 0:
            # secant on log(power) vs log(mu), kept inside the bracket
            a, bb = np.log(mu_lo), np.log(mu_hi)
            fa, fb = np.log(p_lo / budget), np.log(p_hi / budget)
            x = bb - fb * (bb - a) / (fb - fa) if fb != fa else 0.5 * (a + bb)
            lo_w, hi_w = a + 0.05 * (bb - a), bb - 0.05 * (bb - a)
            mu = float(np.exp(np.clip(x, lo_w, hi_w)))
        else:
            mu = 0.5 * mu_hi
            # first step from mu = 0: linear model of power in mu
            if p_lo > p_hi:
                mu = mu_hi * (p_lo - budget) / (p_lo - p_hi)
                mu = min(max(mu, 0.05 * mu_hi), 0.95 * mu_hi)
        v, ok, it = box_solve(mu, b, lo, hi)
        total += it
        if not ok:
            break
        p = c @ (v * v)
        if p <= budget:
            mu_hi, v_hi, p_hi = mu, v, p
        else:
            mu_lo, p_lo = mu, p
        if mu_hi - mu_lo <= 1e-14 * mu_hi:
            break
    return v_hi, True, total
