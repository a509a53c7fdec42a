"""Compiled kernel of the active-set WLS solver (numba), same algorithm as active_set.BoxWLS.

The Hessian is 2 (A'A + diag(dg)) with A 3 x m; each free-set solve uses the Woodbury identity
with a 3x3 system solved by pivoted elimination (Cramer's rule loses ~6 digits here:
S = I + A_F A_F'/dg has entries ~1e6). ws holds the working set (0 free, -1 lower, +1 upper)
and is updated in place so the next call warm-starts from it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _solve3(S_in, r_in):
    """Solve the 3x3 system S x = r by Gaussian elimination with partial pivoting."""
    S = S_in.copy()
    r = r_in.copy()
    for col in range(3):
        piv = col
        for row in range(col + 1, 3):
            if abs(S[row, col]) > abs(S[piv, col]):
                piv = row
        if piv != col:
            for k in range(3):
                tmp = S[col, k]
                S[col, k] = S[piv, k]
                S[piv, k] = tmp
            tmp = r[col]
            r[col] = r[piv]
            r[piv] = tmp
        for row in range(col + 1, 3):
            f = S[row, col] / S[col, col]
            for k in range(col, 3):
                S[row, k] -= f * S[col, k]
            r[row] -= f * r[col]
    x = np.empty(3)
    for row in range(2, -1, -1):
        acc = r[row]
        for k in range(row + 1, 3):
            acc -= S[row, k] * x[k]
        x[row] = acc / S[row, row]
    return x


@njit(cache=True)
def _free_solution(A, dg, bres, pref_lin, ws, vF, S, Zr):
    """vF_j for the free variables (ws_j = 0) with the fixed ones folded into bres (Woodbury).

    (A_F'A_F + diag(dg_F)) v_F = A_F' bres + pref_lin_F, solved as
    v_F = (r - A_F' y) / dg_F with S y = Zr, S = I + A_F diag(1/dg_F) A_F', Zr = A_F (r/dg_F).
    """
    m = A.shape[1]
    for k in range(3):
        Zr[k] = 0.0
        for l2 in range(3):
            S[k, l2] = 1.0 if k == l2 else 0.0
    for j in range(m):
        if ws[j] == 0:
            rj = A[0, j] * bres[0] + A[1, j] * bres[1] + A[2, j] * bres[2] + pref_lin[j]
            inv = 1.0 / dg[j]
            for k in range(3):
                zk = A[k, j] * inv
                Zr[k] += zk * rj
                for l2 in range(3):
                    S[k, l2] += zk * A[l2, j]
    y = _solve3(S, Zr)
    for j in range(m):
        if ws[j] == 0:
            rj = A[0, j] * bres[0] + A[1, j] * bres[1] + A[2, j] * bres[2] + pref_lin[j]
            vF[j] = (rj - (A[0, j] * y[0] + A[1, j] * y[1] + A[2, j] * y[2])) / dg[j]


@njit(cache=True)
def wls_box(A, dg, b, pref_lin, lo, hi, ws, max_iter, feas_tol, dual_tol, crash=False):
    """Primal active set for min ||Av-b||^2 + sum dg v^2 - 2 pref_lin.v, lo <= v <= hi.

    With crash, the start is the unconstrained optimum clipped to the bounds (its clipped
    entries form the working set); otherwise the working set ws of the last call.
    Returns (v, converged, iterations). It gives up before max_iter when the bound released
    in the last iteration blocks the very next step at zero length: the working set and v
    are then exactly those before the release, so the iteration would repeat that pair of
    steps until max_iter (a rounding-level multiplier on a nearly degenerate problem).
    """
    m = A.shape[1]
    v = np.empty(m)
    vF = np.empty(m)
    bres = np.empty(3)
    S = np.empty((3, 3))
    Zr = np.empty(3)
    Av = np.empty(3)
    if crash:
        ws[:] = 0
        _free_solution(A, dg, b, pref_lin, ws, vF, S, Zr)
        for j in range(m):
            ws[j] = -1 if vF[j] < lo[j] else (1 if vF[j] > hi[j] else 0)
    for j in range(m):
        if lo[j] >= hi[j]:
            ws[j] = -1
        if ws[j] < 0:
            v[j] = lo[j]
        elif ws[j] > 0:
            v[j] = hi[j]
        else:
            v[j] = min(max(0.0, lo[j]), hi[j])
    released = -1  # the bound released by the last iteration, if it was a release
    for it in range(1, max_iter + 1):
        # residual target with the fixed variables removed: bres = b - A_W v_W
        bres[0], bres[1], bres[2] = b[0], b[1], b[2]
        nfree = 0
        for j in range(m):
            if ws[j] != 0:
                for k in range(3):
                    bres[k] -= A[k, j] * v[j]
            else:
                nfree += 1
        if nfree > 0:
            _free_solution(A, dg, bres, pref_lin, ws, vF, S, Zr)
            feasible = True
            for j in range(m):
                if ws[j] == 0 and (vF[j] < lo[j] - feas_tol or vF[j] > hi[j] + feas_tol):
                    feasible = False
            if feasible:
                for j in range(m):
                    if ws[j] == 0:
                        v[j] = min(max(vF[j], lo[j]), hi[j])
            else:
                alpha = 1.0
                kblock = -1
                for j in range(m):
                    if ws[j] == 0:
                        dv = vF[j] - v[j]
                        if dv < 0:
                            t = (lo[j] - v[j]) / dv
                        elif dv > 0:
                            t = (hi[j] - v[j]) / dv
                        else:
                            continue
                        if t < alpha or kblock < 0 and t <= alpha:
                            alpha = t
                            kblock = j
                alpha = max(alpha, 0.0)
                if kblock == released and kblock >= 0 and alpha == 0.0:
                    return v, False, it  # a two-step cycle (see the docstring)
                released = -1
                for j in range(m):
                    if ws[j] == 0:
                        v[j] = min(max(v[j] + alpha * (vF[j] - v[j]), lo[j]), hi[j])
                if kblock >= 0:
                    if vF[kblock] < v[kblock] or vF[kblock] < lo[kblock]:
                        ws[kblock] = -1
                        v[kblock] = lo[kblock]
                    else:
                        ws[kblock] = 1
                        v[kblock] = hi[kblock]
                continue
        # multipliers of the active bounds from the gradient g = A'(Av - b) + dg v - pref_lin
        Av[0], Av[1], Av[2] = 0.0, 0.0, 0.0
        for j in range(m):
            for k in range(3):
                Av[k] += A[k, j] * v[j]
        gmax = 0.0
        worst = 0.0
        kw = -1
        for j in range(m):
            g = (
                A[0, j] * (Av[0] - b[0])
                + A[1, j] * (Av[1] - b[1])
                + A[2, j] * (Av[2] - b[2])
                + dg[j] * v[j]
                - pref_lin[j]
            )
            gmax = max(gmax, abs(g))
            if lo[j] >= hi[j] or ws[j] == 0:
                continue
            lam = g if ws[j] < 0 else -g
            if lam < worst:
                worst = lam
                kw = j
        if kw < 0 or worst >= -dual_tol * (1.0 + gmax):
            return v, True, it
        ws[kw] = 0
        released = kw
    return v, False, max_iter


@njit(cache=True)
def _power(c, v):
    s = 0.0
    for j in range(v.size):
        s += c[j] * v[j] * v[j]
    return s


@njit(cache=True)
def wls_power(
    A,
    w2,
    pref_lin,
    c,
    budget,
    b,
    lo,
    hi,
    ws,
    max_iter,
    feas_tol,
    dual_tol,
    rel_tol,
    max_evals,
    crash,
):
    """Box WLS with the power limit sum c v^2 <= budget: multiplier search around wls_box.

    Same algorithm as radopt.allocation.power_search (bracket by factors of 8, then a
    safeguarded secant on log power vs log mu), returning the feasible end of the bracket.
    Returns (v, ok, total inner iterations).
    """
    v0, ok, it = wls_box(A, w2, b, pref_lin, lo, hi, ws, max_iter, feas_tol, dual_tol, crash)
    total = it
    if not ok:
        return v0, False, total
    p0 = _power(c, v0)
    if not np.isfinite(budget) or p0 <= budget:
        return v0, True, total
    mu_lo, p_lo = 0.0, p0
    mu_hi = 1.0
    v_hi = v0
    p_hi = np.inf
    found = False
    for _ in range(60):
        v, ok, it = wls_box(
            A, w2 + mu_hi * c, b, pref_lin, lo, hi, ws, max_iter, feas_tol, dual_tol
        )
        total += it
        if not ok:
            return v0, False, total
        p = _power(c, v)
        if p <= budget:
            v_hi, p_hi, found = v, p, True
            break
        mu_lo, p_lo = mu_hi, p
        mu_hi *= 8.0
    if not found:
        return v0, False, total
    for _ in range(max_evals):
        if p_hi >= budget * (1.0 - rel_tol):
            break
        if mu_lo > 0:
            a, bb = np.log(mu_lo), np.log(mu_hi)
            fa, fb = np.log(p_lo / budget), np.log(p_hi / budget)
            x = bb - fb * (bb - a) / (fb - fa) if fb != fa else 0.5 * (a + bb)
            x = min(max(x, a + 0.05 * (bb - a)), bb - 0.05 * (bb - a))
            mu = np.exp(x)
        else:
            mu = 0.5 * mu_hi
            if p_lo > p_hi:
                mu = mu_hi * (p_lo - budget) / (p_lo - p_hi)
                mu = min(max(mu, 0.05 * mu_hi), 0.95 * mu_hi)
        v, ok, it = wls_box(A, w2 + mu * c, b, pref_lin, lo, hi, ws, max_iter, feas_tol, dual_tol)
        total += it
        if not ok:
            break
        p = _power(c, v)
        if p <= budget:
            mu_hi, v_hi, p_hi = mu, v, p
        else:
            mu_lo, p_lo = mu, p
        if mu_hi - mu_lo <= 1e-14 * mu_hi:
            break
    return v_hi, True, total


@njit(cache=True)
def wls_alloc(
    A,
    w2,
    pref_lin,
    c,
    budget,
    tau,
    tau_fixed,
    gain,
    b_prev,
    lo,
    hi,
    ws,
    max_iter,
    feas_tol,
    dual_tol,
    rel_tol,
    max_evals,
    crash_d2,
):
    """The whole active-set allocation from a torque: scaled target, start choice, solve.

    b = (tau - tau_fixed) * gain; the solve starts from the last working set unless b moved
    by more than sqrt(crash_d2) since the last call (b_prev, updated in place).
    Returns (v, ok, iterations, b).
    """
    b = np.empty(3)
    d2 = 0.0
    for k in range(3):
        b[k] = (tau[k] - tau_fixed[k]) * gain[k]
        d2 += (b[k] - b_prev[k]) ** 2
        b_prev[k] = b[k]
    v, ok, it = wls_power(
        A,
        w2,
        pref_lin,
        c,
        budget,
        b,
        lo,
        hi,
        ws,
        max_iter,
        feas_tol,
        dual_tol,
        rel_tol,
        max_evals,
        d2 > crash_d2,
    )
    return v, ok, it, b
