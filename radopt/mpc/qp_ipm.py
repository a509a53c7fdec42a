"""Primal-dual interior point for the stage-structured NMPC QP, each Newton step a Riccati solve.

The QP of one real-time iteration, in the increments (dx_k, dv_k), k = 0 .. N-1, dx_0 = 0,
dx_k+1 = A_k dx_k + B_k dv_k, with p_k = dv_k-1 (p_0 = 0):

    min  sum_k 1/2 [dx; p; dv]' [Qxx 0 Svx'; 0 Qpp Svp'; Svx Svp R] [dx; p; dv]
               + qx' dx + qp' p + rv' dv
    s.t. lv_k <= dv_k <= uv_k,   lg_k <= g_k + Gx_k dx_k + Gv_k dv_k <= ug_k.

Mehrotra predictor-corrector (Nocedal & Wright, Numerical Optimization, 2nd ed., sec. 16.6)
on the inequalities with slacks s and multipliers lam; the equalities (dynamics) are kept
exactly by the Riccati recursion, so each Newton step is the same LQ problem with the stage
Hessian raised by G' (lam/s) G and the gradient by the constraint terms: O(N) per iteration,
which the condensed QP (O(N^3)) is not. Variables with a zero-width box (a failed pair) are
held by a stiff quadratic instead of two opposite inequalities, which an interior point cannot
keep strictly feasible.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

INF = 1e20
"""Bounds beyond this are absent (no inequality row)."""
FIXED_WEIGHT = 1e8
"""Weight of the quadratic that holds a zero-width box's variable, per scaled unit squared."""


@dataclass(frozen=True)
class IpmResult:
    """Solution dv (N, nu), dx (N, nx), whether it converged, iterations, final residuals."""

    dv: np.ndarray
    dx: np.ndarray
    converged: bool
    iterations: int
    mu: float
    primal_residual: float
    dual_residual: float
    violation: float = 0.0  # largest excess of an inequality row over its bound at dv, dx


def _rows(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the finite upper and lower bounds."""
    return hi < INF, lo > -INF


def solve_stage_qp(
    b: dict,
    lv: np.ndarray,
    uv: np.ndarray,
    lg: np.ndarray,
    ug: np.ndarray,
    lq_factor: Callable[[dict], object],
    lq_rhs: Callable[..., tuple[np.ndarray, np.ndarray]],
    tol: float = 1e-13,
    max_iter: int = 80,
) -> IpmResult:
    """Solve the stage QP above. b: the stage blocks (StructuredNMPC._evaluate_stages) with
    the constraint values g (N, ng) and Jacobians Gx, Gv; lv, uv (N, nu): the increment box;
    lg, ug (N, ng): the constraint bounds; lq_factor(blocks) and lq_rhs(factor, qx, qp, rv)
    -> (dv, dx): the equality-constrained LQ solve (the Riccati recursion, factored once per
    iteration for the predictor and the corrector). tol: on the complementarity mu and the
    residuals, relative to the problem's gradient scale.
    """
    N, nu = lv.shape
    fixed = (uv - lv) <= 1e-12
    free = ~fixed
    v_fix = np.where(fixed, 0.5 * (lv + uv), 0.0)
    # a variable held at 0 in every stage (a failed pair) is removed exactly
    gone = fixed.all(axis=0) & (np.abs(v_fix) == 0.0).all(axis=0)
    if gone.any():
        b = _without(b, gone)
        fixed = fixed & ~gone[None, :]
    Gx, Gv, g0 = b["Gx"], b["Gv"], b["g"]
    # inequality rows: box upper / lower (free variables only), constraint upper / lower
    bu, bl = _rows(lv, uv)
    bu &= free
    bl &= free
    cu, cl = _rows(lg - g0, ug - g0)
    du_b, dl_b = np.where(bu, uv, 0.0), np.where(bl, -lv, 0.0)
    du_c, dl_c = np.where(cu, ug - g0, 0.0), np.where(cl, g0 - lg, 0.0)
    masks = (bu, bl, cu, cl)
    m = int(sum(k.sum() for k in masks))
    dv = np.clip(np.zeros((N, nu)), lv, uv)
    # the start obeys the dynamics (the Newton steps keep what the start has): roll dx out
    dx = np.zeros((N, b["A"].shape[1]))
    for k in range(N - 1):
        dx[k + 1] = b["A"][k] @ dx[k] + b["B"][k] @ dv[k]
    R_fix = b["R"] + FIXED_WEIGHT * np.einsum("ki,ij->kij", fixed.astype(float), np.eye(nu))
    gscale = 1.0 + max(
        float(np.abs(b["qx"]).max(initial=0.0)), float(np.abs(b["rv"]).max(initial=0.0))
    )

    def row_values(dx, dv):
        a = np.einsum("kij,kj->ki", Gx, dx) + np.einsum("kij,kj->ki", Gv, dv)
        return dv, -dv, a, -a

    def slack_residuals(dx, dv, s):
        vals = row_values(dx, dv)
        ds = (du_b, dl_b, du_c, dl_c)
        return [
            np.where(mk, v + sk - d, 0.0) for v, sk, d, mk in zip(vals, s, ds, masks, strict=True)
        ]

    dmax = max(float(np.abs(d).max(initial=0.0)) for d in (du_b, dl_b, du_c, dl_c))
    # start: slacks at least 1 from their bounds (an infeasible start is allowed)
    vals = row_values(dx, dv)
    ds = (du_b, dl_b, du_c, dl_c)
    s = [
        np.where(mk, np.maximum(d - v, 1.0), 1.0) for v, d, mk in zip(vals, ds, masks, strict=True)
    ]
    lam = [np.where(mk, 1.0, 0.0) for mk in masks]

    def gradients(dx, dv, lam):
        """Gradient of the Lagrangian in (dx, p, dv) per stage, inequality terms included."""
        p = np.vstack([np.zeros((1, nu)), dv[:-1]])
        gx = np.einsum("kij,kj->ki", b["Qxx"], dx) + np.einsum("kji,kj->ki", b["Svx"], dv)
        gx += b["qx"]
        gp = p @ b["Qpp"].T + dv @ b["Svp"] + b["qp"]
        gv = np.einsum("kij,kj->ki", b["Svx"], dx) + p @ b["Svp"].T
        gv += np.einsum("kij,kj->ki", R_fix, dv) + b["rv"]
        gv -= FIXED_WEIGHT * np.where(fixed, v_fix, 0.0)
        lc = lam[2] - lam[3]
        gx += np.einsum("kji,kj->ki", Gx, lc)
        gv += np.einsum("kji,kj->ki", Gv, lc) + lam[0] - lam[1]
        return gx, gp, gv

    def factor():
        """The Newton system's LQ factor at the current (s, lam)."""
        W = [np.where(mk, lk / sk, 0.0) for lk, sk, mk in zip(lam, s, masks, strict=True)]
        wc = W[2] + W[3]
        GxW = Gx.transpose(0, 2, 1) * wc[:, None, :]
        GvW = Gv.transpose(0, 2, 1) * wc[:, None, :]
        nb = {
            "A": b["A"],
            "B": b["B"],
            "Qpp": b["Qpp"],
            "Svp": b["Svp"],
            "Qxx": b["Qxx"] + GxW @ Gx,
            "Svx": b["Svx"] + GvW @ Gx,
            "R": R_fix + GvW @ Gv + np.einsum("ki,ij->kij", W[0] + W[1], np.eye(nu)),
        }
        return lq_factor(nb)

    def newton(fac, gx, gp, gv, r_s, r_c):
        """Newton step for the right-hand sides (r_d from gx, gp, gv; r_s; r_c)."""
        e = [
            np.where(mk, (lk * rs - rc) / sk, 0.0)
            for lk, sk, rs, rc, mk in zip(lam, s, r_s, r_c, masks, strict=True)
        ]
        ec = e[2] - e[3]
        ddv, ddx = lq_rhs(
            fac,
            gx + np.einsum("kji,kj->ki", Gx, ec),
            gp,
            gv + np.einsum("kji,kj->ki", Gv, ec) + e[0] - e[1],
        )
        dvals = row_values(ddx, ddv)
        dss = [np.where(mk, -rs - dvk, 0.0) for rs, dvk, mk in zip(r_s, dvals, masks, strict=True)]
        dls = [
            np.where(mk, -(rc + lk * dsk) / sk, 0.0)
            for rc, lk, dsk, sk, mk in zip(r_c, lam, dss, s, masks, strict=True)
        ]
        return ddv, ddx, dss, dls

    def max_step(x, dx):
        a = 1.0
        for xk, dk, mk in zip(x, dx, masks, strict=True):
            neg = mk & (dk < 0)
            if neg.any():
                a = min(a, float(np.min(-xk[neg] / dk[neg])))
        return a

    mu, rp, rd = np.inf, np.inf, np.inf
    converged = False
    it = 0
    while it < max_iter:
        it += 1
        gx, gp, gv = gradients(dx, dv, lam)
        r_s = slack_residuals(dx, dv, s)
        mu = sum(
            float((sk * lk)[mk].sum()) for sk, lk, mk in zip(s, lam, masks, strict=True)
        ) / max(m, 1)
        rp = max(float(np.abs(r).max(initial=0.0)) for r in r_s)
        rd = float(np.abs(_reduced_gradient(b, gx, gp, gv)).max(initial=0.0))
        if mu <= tol and rp <= tol * (1.0 + dmax) and rd <= tol * gscale:
            converged = True
            break
        # predictor
        r_c = [sk * lk for sk, lk in zip(s, lam, strict=True)]
        fac = factor()
        a_dv, a_dx, a_ds, a_dl = newton(fac, gx, gp, gv, r_s, r_c)
        a_p = max_step(s, a_ds)
        a_d = max_step(lam, a_dl)
        mu_aff = sum(
            float(((sk + a_p * dsk) * (lk + a_d * dlk))[mk].sum())
            for sk, lk, dsk, dlk, mk in zip(s, lam, a_ds, a_dl, masks, strict=True)
        ) / max(m, 1)
        sigma = (mu_aff / mu) ** 3 if mu > 0 else 0.0
        # corrector
        r_c = [
            sk * lk + dsk * dlk - sigma * mu
            for sk, lk, dsk, dlk in zip(s, lam, a_ds, a_dl, strict=True)
        ]
        c_dv, c_dx, c_ds, c_dl = newton(fac, gx, gp, gv, r_s, r_c)
        a_p = min(1.0, 0.995 * max_step(s, c_ds))
        a_d = min(1.0, 0.995 * max_step(lam, c_dl))
        dv = dv + a_p * c_dv
        dx = dx + a_p * c_dx
        s = [np.where(mk, sk + a_p * dk, 1.0) for sk, dk, mk in zip(s, c_ds, masks, strict=True)]
        lam = [
            np.where(mk, lk + a_d * dk, 0.0) for lk, dk, mk in zip(lam, c_dl, masks, strict=True)
        ]
    vals = row_values(dx, dv)
    viol = max(
        float(np.where(mk, v - d, 0.0).max(initial=0.0))
        for v, d, mk in zip(vals, (du_b, dl_b, du_c, dl_c), masks, strict=True)
    )
    return IpmResult(dv, dx, converged, it, mu, rp, rd, viol)


def _without(b: dict, cols: np.ndarray) -> dict:
    """The stage blocks with the variables `cols` decoupled and held at 0.

    Their rows and columns of R, Svx, Svp, Qpp, B and Gv and their gradient entries are zeroed,
    R and Qpp get 1 on the diagonal: the LQ solve returns exactly 0 for them.
    """
    b = dict(b)
    i = np.flatnonzero(cols)
    R = b["R"].copy()
    R[:, i, :] = 0.0
    R[:, :, i] = 0.0
    R[:, i, i] = 1.0
    Qpp = b["Qpp"].copy()
    Qpp[i, :] = 0.0
    Qpp[:, i] = 0.0
    Qpp[i, i] = 1.0
    Svp = b["Svp"].copy()
    Svp[i, :] = 0.0
    Svp[:, i] = 0.0
    Svx, B, Gv = b["Svx"].copy(), b["B"].copy(), b["Gv"].copy()
    Svx[:, i, :] = 0.0
    B[:, :, i] = 0.0
    Gv[:, :, i] = 0.0
    rv, qp = b["rv"].copy(), b["qp"].copy()
    rv[:, i] = 0.0
    qp[:, i] = 0.0
    b.update(R=R, Qpp=Qpp, Svp=Svp, Svx=Svx, B=B, Gv=Gv, rv=rv, qp=qp)
    return b


def _reduced_gradient(b: dict, gx, gp, gv) -> np.ndarray:
    """Gradient in dv with the states eliminated (an adjoint pass): the dual residual.

    d/d dv_k = gv_k + B_k' c_k+1 + gp_k+1, with the costate c_k = gx_k + A_k' c_k+1, c_N = 0
    (p_k+1 = dv_k; z_N carries no cost).
    """
    N = gv.shape[0]
    out = np.empty_like(gv)
    c = np.zeros(gx.shape[1])
    for k in range(N - 1, -1, -1):
        out[k] = gv[k] + (b["B"][k].T @ c + gp[k + 1] if k + 1 < N else 0.0)
        c = gx[k] + b["A"][k].T @ c
    return out
