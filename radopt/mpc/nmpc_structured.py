"""The full thermal NMPC ("full"): the NLP of radopt.mpc.nmpc.FullNMPC, stage by stage.

Same cost terms, constraints, settings (NmpcSettings), current box, power guard and
residual-torque observer as FullNMPC ("full-dense", the reference route; this is a subclass
and the interval's terms come from the one shared `stage_terms`), the same Gauss-Newton
real-time iteration (one QP per step, linearised along the rollout of the shifted previous
plan from the measured state), but:

- one CasADi stage function (x_k, v_k, v_k-1, reference, settings) -> (x_k+1, the interval's
  residuals and constraints, their Jacobians) evaluated over the horizon by `mapaccum`
  (serial): set-up and memory are O(1) and O(N) in the horizon, not O(N^2). Compiled to C
  by default (`NmpcSettings.codegen`, `[nmpc] codegen`: CasADi code generation and the system
  C compiler, cached on disk; the CasADi VM if no compiler). Weights, limits and the model
  parameters are inputs of the stage, so another tuning reuses the compiled library;
- the QP keeps the stage structure (multiple-shooting form in the increments, state
  z_k = (x_k, v_k-1) so the current-rate term is a stage cost). With no inequality active
  it is solved by a Riccati recursion, O(N) (exact: a convex QP's unconstrained minimiser
  that is feasible is its solution). Otherwise (qp "auto") up to N = 20 by the condensed QP
  (built numerically from the stage Jacobians) and DAQP with screened rows, above by a
  primal-dual interior point whose Newton steps are Riccati solves (radopt.mpc.qp_ipm),
  O(N) per iteration. CasADi's HPIPM plugin is an option (qp "hpipm"); it was slow here;
- only the 9 attitude/rate residuals of a stage depend on the state; the current terms have
  constant Jacobians, so their Gauss-Newton blocks are computed once;
- the thermal blocks of the stage sensitivities are diagonal by pair (a pair's two vane
  temperatures depend on that pair's current only; checked on the Jacobian's sparsity):
  the condensed route propagates them as two numbers per pair and interval;
- single-threaded inside a step (BLAS limited to one thread around the linear algebra).

Since the linearisation is along the rollout (no gaps), the multiple-shooting QP is the
condensed QP of FullNMPC with the states kept: same solution (tests/test_nmpc_structured.py).
"""

from __future__ import annotations

import dataclasses
from contextlib import nullcontext
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dtrtri as _trtri

from radopt.compiled import cache_dir, compile_casadi, compile_function  # noqa: F401 (re-export)
from radopt.dynamics.integrators import rk4_step
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.log import logger
from radopt.mpc import qp_ipm
from radopt.mpc.base import stage_references
from radopt.mpc.nmpc import (
    FullNMPC,
    NmpcSettings,
    _param_offset,
    base_param_vector,
    stage_terms,
)
from radopt.status import SolveStatus, status_from_daqp
from radopt.threads import single_thread as _one_thread

QP_SOLVERS = ("auto", "condensed", "ipm", "hpipm")
AUTO_CONDENSED_MAX_HORIZON = 20
"""qp "auto": the condensed QP + DAQP up to this horizon (its O(N^3) is cheap there), the
Riccati interior point above."""
IPM_USABLE_VIOLATION = 1e-6
"""An interior point out of iterations is applied (status inaccurate) only if no linearised
limit is exceeded by more than this, relative to 1 + the largest finite bound; else the step
is not_converged and the supervisor's fallback flies."""
N_REF = 11  # q_ref (4), w_ref (3), attitude weight (1), residual torque (3)
REF_Q, REF_W = slice(0, 4), slice(4, 7)  # a stage's reference quaternion and body rate
N_STATE_RES = 12  # attitude (3), spin-axis direction (3), rate (3), rate cap (3): see the state
SYMBOLIC_SETTINGS = (
    "margin",
    "current_scale_A",
    "dt_s",
    "theta_scale_rad",
    "w_attitude",
    "rate_scale_radps",
    "w_rate",
    "w_transverse",
    "rate_cap_radps",
    "w_rate_cap",
    "w_current",
    "w_current_rate",
    "dT_max_K",
    "dT_uncertainty_K",
    "power_max_W",
)
"""NmpcSettings fields (with `knudsen`) that are inputs of the compiled stage function; the
others (horizon, substeps) shape it."""


class StructuredNMPC(FullNMPC):
    """Full thermal NMPC (RTI) with stage-wise derivatives and a structured QP ("full").

    qp (when a constraint is active): "auto" (condensed + DAQP up to horizon 20, the Riccati
    interior point above), "condensed", "ipm" or "hpipm" (CasADi's plugin). codegen: compile
    the stage function to C (None: settings.codegen; the CasADi VM if no compiler is found).
    single_thread: BLAS/OpenMP on one thread inside the step. screen: DAQP's row screening on
    the condensed route (None: every row). riccati_first: try the unconstrained Riccati step
    before the constrained QP (False: always the constrained route; the same solution).
    """

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        settings: NmpcSettings,
        control_dt_s: float | None = None,
        qp: str = "auto",
        codegen: bool | None = None,
        single_thread: bool = True,
        screen: float | None = 0.5,
        riccati_first: bool = True,
    ) -> None:
        if qp not in QP_SOLVERS:
            raise ValueError(f"qp must be one of {QP_SOLVERS}, got {qp!r}")
        if qp == "hpipm" and not ca.has_conic("hpipm"):
            raise ValueError("qp='hpipm' needs CasADi's hpipm plugin, which this CasADi lacks")
        self.qp_solver = qp
        self.codegen = settings.codegen if codegen is None else codegen
        self._single_thread = single_thread
        self.screen = screen
        self.riccati_first = riccati_first
        super().__init__(model, params, settings, mode="rti", control_dt_s=control_dt_s)
        self.name = "full"

    # -- set-up ---------------------------------------------------------------------------------
    def _build(self) -> None:
        m, s, H, nu = self.model, self.s, self.H, self.nu
        nx = m.nx
        x = ca.SX.sym("x", nx)
        v = ca.SX.sym("v", nu)
        vp = ca.SX.sym("v_prev", nu)
        ref = ca.SX.sym("ref", N_REF)
        qr, wr, wq, d_res = ca.vertsplit(ref, [0, 4, 7, 8, 11])  # ref = [q_ref, w_ref, w_q, d]
        qrc = ca.vertcat(qr[0], -qr[1], -qr[2], -qr[3])
        # settings and model parameters enter as inputs, not constants: another weight,
        # limit or plant parameter reuses the one compiled stage
        sv = ca.SX.sym("settings", len(SYMBOLIC_SETTINGS) + 2)
        s_sym = dataclasses.replace(
            s, **{f: sv[i] for i, f in enumerate(SYMBOLIC_SETTINGS)}, knudsen=(sv[-2], sv[-1])
        )
        base = base_param_vector(self.params)
        pb = ca.SX.sym("params", base.size)
        k_tc = _param_offset("torque_const_Nm")
        pv = ca.vertcat(pb[:k_tc], d_res, pb[k_tc + 3 :])
        prm = ca.vertcat(sv, pb)
        self._prm = np.concatenate(
            [[float(getattr(s, f)) for f in SYMBOLIC_SETTINGS], np.asarray(s.knudsen, float), base]
        )
        Phi = rk4_step(m.f, m.nx, m.nu, m.np, s.substeps)
        xn, res, g, lbg, ubg = stage_terms(m, s_sym, Phi, x, v, vp, pv, qrc, wr, wq)
        ra = ca.vertcat(*res[:3])  # the residuals that depend on the state
        rc = ca.vertcat(*res[3:])  # current and current-rate: linear in (v, v_prev)
        gs = ca.vertcat(*g)
        xv = ca.vertcat(x, v)
        J_xn = ca.jacobian(xn, xv)
        self._pair_sparse = pair_sparse(J_xn.sparsity(), m)
        outs = [
            xn,
            ra,
            ca.densify(ca.jacobian(ra, xv)),
            gs,
            ca.densify(ca.jacobian(gs, xv)),
            ca.densify(J_xn),
        ]
        stage = ca.Function("radopt_nmpc_stage", [x, v, vp, ref, prm], outs)
        # the current terms' Jacobians are constant: computed once
        jc = ca.Function("jc", [v, vp, prm], [ca.jacobian(rc, v), ca.jacobian(rc, vp)])
        Cv, Cp = (np.asarray(a.full()) for a in jc(np.zeros(nu), np.zeros(nu), self._prm))
        self._Cv, self._Cp = Cv, Cp
        self.n_stage_res, self.ng_stage = int(ra.numel()) + int(rc.numel()), int(gs.numel())
        self.ng = self.ng_stage * H
        bounds = ca.Function("bounds", [prm], [ca.vertcat(*lbg), ca.vertcat(*ubg)])
        lbs, ubs = (np.asarray(a.full()).ravel() for a in bounds(self._prm))
        self._lbg, self._ubg = np.tile(lbs, H), np.tile(ubs, H)
        self.compiled = False
        self.stage_library: Path | None = None
        self.codegen_note = "codegen off" if not self.codegen else ""
        self.compile_s = 0.0
        self.compile_cached = False
        if self.codegen:  # the stage alone: one library for every horizon and tuning
            c = compile_casadi(stage)
            self.codegen_note, self.compile_s, self.compile_cached = c.note, c.compile_s, c.cached
            if c.function is not None:
                stage, self.compiled, self.stage_library = c.function, True, c.library
            else:  # slower (about 5x on the stage evaluation), never silent
                logger.warning(
                    "full NMPC: stage function not compiled (%s); running in CasADi's "
                    "virtual machine",
                    c.note,
                )
        self.stage = stage
        acc = stage.mapaccum("radopt_nmpc_horizon", H)
        self.F = acc
        # zero-copy buffers: inputs x0, V (nu, H), V_prev (nu, H), ref (N_REF, H)
        self._buf, self._eval = acc.buffer()
        self._x0_in = np.zeros(nx)
        self._V_in = np.zeros(nu * H)
        self._Vp_in = np.zeros(nu * H)
        self._ref_in = np.zeros(N_REF * H)
        self._prm_in = np.tile(self._prm, H)  # constant over the horizon and the run
        ins = (self._x0_in, self._V_in, self._Vp_in, self._ref_in, self._prm_in)
        for i, a in enumerate(ins):
            self._buf.set_arg(i, memoryview(a))
        self._outs = [np.zeros(acc.sparsity_out(i).nnz()) for i in range(acc.n_out())]
        for i, o in enumerate(self._outs):
            self._buf.set_res(i, memoryview(o))
        self._set_current_cap()
        if self.qp_solver == "hpipm":
            self._build_hpipm()

    def set_environment(self, params: ModelParams) -> None:
        """This moment's environment in every stage's parameters (the Sun, its pressure, the
        nadir, the wind and the field enter the compiled stage as inputs), and in the
        outputs its observer subtracts."""
        super().set_environment(params)  # self.params and self._p0 (the observer's)
        k0 = len(SYMBOLIC_SETTINGS) + 2
        self._prm[k0:] = self._p0
        self._prm_in.reshape(self.H, -1)[:, k0:] = self._p0

    def _horizon_parameters(self, ref) -> np.ndarray:
        """Nothing after the reference now: the stages' references and parameters are the
        compiled stage's own inputs (filled in _evaluate_stages and set_environment)."""
        return np.zeros(0)

    def _stage_arrays(self):
        """The last evaluation's outputs as per-stage arrays (N, rows, cols)."""
        H, nx, nu = self.H, self.model.nx, self.nu

        def blocks(a, r, c):  # horzcat of H column-major (r, c) blocks
            return a.reshape(H, c, r).transpose(0, 2, 1)

        ng = self.ng_stage
        X = self._outs[0].reshape(H, nx)  # x_1 .. x_N
        ra = self._outs[1].reshape(H, N_STATE_RES)
        Ja = blocks(self._outs[2], N_STATE_RES, nx + nu)
        g = self._outs[3].reshape(H, ng)
        G = blocks(self._outs[4], ng, nx + nu)
        AB = blocks(self._outs[5], nx, nx + nu)
        return X, ra, Ja, g, G, AB

    # -- the Gauss-Newton blocks ----------------------------------------------------------------
    def _evaluate_stages(self, v0: np.ndarray, P: np.ndarray):
        """Roll out and linearise every interval; the Gauss-Newton stage blocks.

        Returns (Q, S, R, q, r) in the increments (dz_k, dv_k) with z_k = (x_k, v_k-1): the
        stage Hessian 2 J'J split into Q (z, z), S (v, z), R (v, v), its gradient 2 J'r split
        into q (z) and r (v); and the constraint values and Jacobians (g, Gz, Gv) and the
        dynamics (A, B) of the state part.
        """
        m, H, nu = self.model, self.H, self.nu
        nx = m.nx
        V = v0.reshape(H, nu)
        Vp = np.vstack([P[nx + 8 : nx + 8 + nu], V[:-1]])
        self._x0_in[:] = P[:nx]
        self._V_in[:] = V.ravel()
        self._Vp_in[:] = Vp.ravel()
        now = np.concatenate([P[nx : nx + 8], P[nx + 8 + nu : nx + 11 + nu]])
        self._ref_in[:] = np.tile(now, H)
        ref = getattr(self, "_ref_now", None)
        if ref is not None:  # a moving reference (nadir, a target) over the stages
            R = self._ref_in.reshape(H, N_REF)
            R[:, REF_Q], R[:, REF_W] = stage_references(ref, H, self.s.dt_s)
        self._eval()
        X, ra, Ja, g, G, AB = self._stage_arrays()
        rc = V @ self._Cv.T + Vp @ self._Cp.T  # (H, 2 nu)
        Jx, Jv = Ja[:, :, :nx], Ja[:, :, nx:]
        JxT = Jx.transpose(0, 2, 1)
        JvT = Jv.transpose(0, 2, 1)
        Cv, Cp = self._Cv, self._Cp
        Qxx = 2.0 * JxT @ Jx
        Qpp = 2.0 * Cp.T @ Cp
        Svx = 2.0 * JvT @ Jx
        Svp = 2.0 * Cv.T @ Cp
        R = 2.0 * (JvT @ Jv + Cv.T @ Cv)
        R += 1e-9 * np.eye(nu)
        qx = 2.0 * np.einsum("kij,ki->kj", Jx, ra)
        qp = 2.0 * rc @ Cp
        rv = 2.0 * (np.einsum("kij,ki->kj", Jv, ra) + rc @ Cv)
        return {
            "X": X,
            "Qxx": Qxx,
            "Qpp": Qpp,
            "Svx": Svx,
            "Svp": Svp,
            "R": R,
            "qx": qx,
            "qp": qp,
            "rv": rv,
            "g": g,
            "Gx": G[:, :, :nx],
            "Gv": G[:, :, nx:],
            "A": AB[:, :, :nx],
            "B": AB[:, :, nx:],
        }

    # -- condensed QP (the reference route, and the fallback without HPIPM) ---------------------
    def condensed_qp(self, v0, P, lb, ub, blocks: dict | None = None):
        """The condensed QP (FullNMPC's) built from the stage blocks: (H, f, A, bl, bu).

        blocks: the stage blocks of this (v0, P) if already evaluated (the last evaluation's
        buffers must be these).

        States are eliminated through the stage sensitivities dx_k/dv_j, propagated as
        dx_k+1 = A_k dx_k + B_k dv_k; the thermal part of A_k is diagonal by pair (2x2 per pair),
        so it is propagated as such, and only the 7 attitude/rate rows are dense.
        """
        if not self._pair_sparse:
            raise RuntimeError("the condensed route needs the pair structure of the model")
        b = self._evaluate_stages(v0, P) if blocks is None else blocks
        m, H, nu = self.model, self.H, self.nu
        nx, n, lay = m.nx, m.n_pairs, m.layout
        ia, ita, itb = lay.attitude_rate, lay.T_a, lay.T_b
        A, B = b["A"], b["B"]
        # thermal sensitivities: Ta_k+1 = a11 Ta + a12 Tb + ba v (per pair), same for Tb
        idx = np.arange(n)
        a11 = A[:, ita, ita][:, idx, idx]
        a12 = A[:, ita, itb][:, idx, idx]
        a21 = A[:, itb, ita][:, idx, idx]
        a22 = A[:, itb, itb][:, idx, idx]
        ba = B[:, ita, :][:, idx, idx]
        bb = B[:, itb, :][:, idx, idx]
        # S[k] = dx_k / dv (nx, H nu); attitude rows dense, thermal rows pair-diagonal
        Sa = np.zeros((H, 7, H * nu))  # attitude/rate part of dx_k/dv, k = 0 .. H-1
        Ta = np.zeros((H, H, n))  # dTa_k/dv_j for the same pair (j-th block)
        Tb = np.zeros((H, H, n))
        for k in range(H - 1):
            Aaa, AaTa, AaTb = A[k][ia, ia], A[k][ia, ita], A[k][ia, itb]
            Sa[k + 1] = Aaa @ Sa[k]
            # the thermal columns of the attitude rows: (7, n) times pair-diagonal blocks
            Sa[k + 1] += np.einsum("ip,jp->ijp", AaTa, Ta[k]).reshape(7, H * nu)
            Sa[k + 1] += np.einsum("ip,jp->ijp", AaTb, Tb[k]).reshape(7, H * nu)
            Sa[k + 1][:, k * nu : (k + 1) * nu] += B[k][ia, :]
            Ta[k + 1] = a11[k] * Ta[k] + a12[k] * Tb[k]
            Tb[k + 1] = a21[k] * Ta[k] + a22[k] * Tb[k]
            Ta[k + 1, k] += ba[k]
            Tb[k + 1, k] += bb[k]

        def through_states(Mx):  # Mx (H, rows, nx) -> (H, rows, H nu): Mx_k dx_k / dv
            out = Mx[:, :, ia] @ Sa
            rows = Mx.shape[1]
            for k in range(H):
                out[k] += (
                    Mx[k][:, ita][:, None, :] * Ta[k][None]
                    + Mx[k][:, itb][:, None, :] * Tb[k][None]
                ).reshape(rows, H * nu)
            return out

        # stage Jacobians of the state-dependent residuals and the constraints, in v
        _, ra, Ja, g, G, _ = self._stage_arrays()
        Jr = through_states(Ja[:, :, :nx])
        Jg = through_states(G[:, :, :nx])
        for k in range(H):
            Jr[k][:, k * nu : (k + 1) * nu] += Ja[k][:, nx:]
            Jg[k][:, k * nu : (k + 1) * nu] += G[k][:, nx:]
        Jr = Jr.reshape(H * N_STATE_RES, H * nu)
        Jg = Jg.reshape(H * self.ng_stage, H * nu)
        # the current terms: constant block-tridiagonal Hessian, gradient stage by stage
        if getattr(self, "_Hc", None) is None:
            Hc = np.zeros((H * nu, H * nu))
            R0 = 2.0 * self._Cv.T @ self._Cv + 1e-9 * np.eye(nu)
            R1 = 2.0 * self._Cp.T @ self._Cp
            X = 2.0 * self._Cp.T @ self._Cv  # d^2 / dv_k-1 dv_k
            for k in range(H):
                sl = slice(k * nu, (k + 1) * nu)
                Hc[sl, sl] = R0 + (R1 if k + 1 < H else 0.0)
                if k > 0:
                    pl = slice((k - 1) * nu, k * nu)
                    Hc[pl, sl] = X
                    Hc[sl, pl] = X.T
            self._Hc = Hc
        rv, qp = b["rv"], b["qp"]  # current-term gradients in v_k and in v_k-1 (stage k)
        fc = rv - 2.0 * np.einsum("kij,ki->kj", Ja[:, :, nx:], ra)
        fc[:-1] += qp[1:]
        Hm = 2.0 * (Jr.T @ Jr) + self._Hc
        f = 2.0 * (Jr.T @ ra.ravel()) + fc.ravel()
        gv = g.ravel()
        bu = np.minimum(np.concatenate([ub - v0, self._ubg - gv]), 1e30)
        bl = np.maximum(np.concatenate([lb - v0, self._lbg - gv]), -1e30)
        return Hm, f, Jg, bl, bu

    # -- Riccati (no constraint active) ---------------------------------------------------------
    def riccati_solve(self, b: dict) -> tuple[np.ndarray, np.ndarray]:
        """The QP without its inequalities, by a Riccati recursion over the stages: O(N).

        State z_k = (dx_k, dv_k-1), z_0 = 0, z_k+1 = [A_k 0; 0 0] z_k + [B_k; I] dv_k.
        Returns (dv (N, nu), dx (N, nx): the state increments at the intervals' starts).
        """
        return self.riccati_rhs(self.riccati_factor(b), b["qx"], b["qp"], b["rv"])

    def riccati_factor(self, b: dict) -> tuple:
        """The backward sweep's matrices (feedback gains K_k, L_k^-1, L_k^-1 S~_k), no gradient.

        Ru_k = L L' is inverted through L^-1 (LAPACK potrf + trtri): at these sizes two
        triangular solves with nz right-hand sides cost 4x the matrix products.
        """
        H, nu, nx = self.H, self.nu, self.model.nx
        nz = nx + nu
        Pm = np.zeros((nz, nz))
        K = np.empty((H, nu, nz))
        Lis = np.empty((H, nu, nu))
        Yss = np.empty((H, nu, nz))
        Sx = np.empty((nu, nz))  # S + B~' P A~
        Sx[:, nx:] = b["Svp"]
        Pn = np.zeros((nz, nz))
        for k in range(H - 1, -1, -1):
            A, B = b["A"][k], b["B"][k]
            # B~' P = B' P_x. + P_p. ; A~' P A~ only touches the x block
            PB = Pm[:, :nx] @ B + Pm[:, nx:]  # (nz, nu): P B~
            Ru = b["R"][k] + B.T @ PB[:nx] + PB[nx:]
            Sx[:, :nx] = b["Svx"][k] + PB[:nx].T @ A
            L, info = _potrf(Ru, lower=1, clean=1)
            if info != 0:
                raise np.linalg.LinAlgError(f"Riccati: stage {k} Hessian not positive definite")
            Li, _ = _trtri(L, lower=1)
            Ys = Li @ Sx
            K[k], Lis[k], Yss[k] = -(Li.T @ Ys), Li, Ys
            Pn[:nx, :nx] = b["Qxx"][k] + A.T @ Pm[:nx, :nx] @ A
            Pn[nx:, nx:] = b["Qpp"]
            Pn[:nx, nx:] = 0.0
            Pn[nx:, :nx] = 0.0
            Pn -= Ys.T @ Ys
            Pm = 0.5 * (Pn + Pn.T)
        return K, Lis, Yss, b["A"], b["B"]

    def riccati_rhs(self, fac: tuple, qx, qp, rv) -> tuple[np.ndarray, np.ndarray]:
        """(dv, dx) for the gradient (qx, qp, rv) with a factored backward sweep: O(N nz nu)."""
        K, Lis, Yss, A, B = fac
        H, nu, nx = self.H, self.nu, self.model.nx
        kf = np.empty((H, nu))
        px = np.zeros(nx)
        pp = np.zeros(nu)
        for k in range(H - 1, -1, -1):
            ys = Lis[k] @ (rv[k] + B[k].T @ px + pp)
            kf[k] = -(Lis[k].T @ ys)
            pz = Yss[k].T @ ys
            px = qx[k] + A[k].T @ px - pz[:nx]
            pp = qp[k] - pz[nx:]
        return _riccati_forward(K, kf, A, B)

    def riccati_solve_generic(self, b: dict) -> tuple[np.ndarray, np.ndarray]:
        """The Riccati recursion written plainly (Cholesky solves): the reference for riccati_solve.

        State z_k = (dx_k, dv_k-1), z_0 = 0, z_k+1 = [A_k 0; 0 0] z_k + [B_k; I] dv_k.
        Returns (dv (N, nu), dx (N, nx): the state increments at the intervals' starts).
        """
        H, nu, nx = self.H, self.nu, self.model.nx
        nz = nx + nu
        Pm = np.zeros((nz, nz))
        pv = np.zeros(nz)
        K = np.empty((H, nu, nz))
        kf = np.empty((H, nu))
        Q = np.zeros((nz, nz))
        S = np.zeros((nu, nz))
        qz = np.zeros(nz)
        for k in range(H - 1, -1, -1):
            A, B = b["A"][k], b["B"][k]
            Q[:nx, :nx] = b["Qxx"][k]
            Q[nx:, nx:] = b["Qpp"]
            S[:, :nx] = b["Svx"][k]
            S[:, nx:] = b["Svp"]
            qz[:nx], qz[nx:] = b["qx"][k], b["qp"][k]
            # B~' P = B' P_x. + P_p. ; A~' P A~ only touches the x block
            PB = Pm[:, :nx] @ B + Pm[:, nx:]  # (nz, nu): P B~
            Ru = b["R"][k] + B.T @ PB[:nx] + PB[nx:]
            Sx = S.copy()
            Sx[:, :nx] += PB[:nx].T @ A
            su = b["rv"][k] + B.T @ pv[:nx] + pv[nx:]
            L = np.linalg.cholesky(Ru)
            Kk = -_chol_solve(L, Sx)
            kk = -_chol_solve(L, su)
            K[k], kf[k] = Kk, kk
            Pn = Q.copy()
            Pn[:nx, :nx] += A.T @ Pm[:nx, :nx] @ A
            Pn += Sx.T @ Kk
            pn = qz.copy()
            pn[:nx] += A.T @ pv[:nx]
            pn += Sx.T @ kk
            Pm = 0.5 * (Pn + Pn.T)
            pv = pn
        return _riccati_forward(K, kf, b["A"], b["B"])

    def riccati_step(self, v0, P, lb, ub) -> tuple[np.ndarray | None, dict]:
        """Riccati solution if it violates no bound and no linearised constraint, else None.

        A convex QP's unconstrained minimiser that is feasible is its solution, so this is
        exact whenever it is returned; otherwise the caller solves the constrained QP.
        """
        b = self._evaluate_stages(v0, P)
        self._last_blocks = b
        try:
            dv, dx = self.riccati_solve(b)
        except np.linalg.LinAlgError:  # a stage Hessian not positive definite: the QP solvers
            return None, {"qp_riccati": "factorisation failed"}
        d = dv.ravel()
        tol = 1e-9
        if np.any(d > ub - v0 + tol) or np.any(d < lb - v0 - tol):
            return None, {"qp_riccati": "bounds"}
        gl = b["g"] + np.einsum("kij,kj->ki", b["Gx"], dx) + np.einsum("kij,kj->ki", b["Gv"], dv)
        gl = gl.ravel()
        if np.any(gl > self._ubg + tol) or np.any(gl < self._lbg - tol):
            return None, {"qp_riccati": "constraints"}
        return d, {"qp_riccati": "optimal", "qp_iterations": 0}

    # -- HPIPM ----------------------------------------------------------------------------------
    def _build_hpipm(self) -> None:
        """Sparsity of the multiple-shooting QP and the CasADi HPIPM conic.

        Variables [z_0, v_0, z_1, v_1, ..., z_N], z_k = (dx_k, dv_k-1) (nz = nx + nu);
        z_0 is fixed (bounds 0: the measured state and the previous command). Rows
        [gap_0, con_0, gap_1, con_1, ...]: z_k+1 = [A_k 0; 0 0] z_k + [B_k; I] v_k and the
        interval's linearised constraints [G_x 0] z_k + G_v v_k.
        """
        from scipy.sparse import coo_matrix

        H, nu, nx, ng = self.H, self.nu, self.model.nx, self.ng_stage
        nz = nx + nu
        nw = nz + nu  # one stage's variables
        nvar = H * nw + nz
        col0 = np.arange(H) * nw  # first column of stage k
        row0 = np.arange(H) * (nz + ng)  # first row of gap_k
        nrow = H * (nz + ng)
        # Hessian: a dense (nw, nw) block per stage, in the raw order blocks[k].ravel()
        ii, jj = np.meshgrid(np.arange(nw), np.arange(nw), indexing="ij")
        hr = (col0[:, None, None] + ii[None]).ravel()
        hc = (col0[:, None, None] + jj[None]).ravel()
        self._h_perm, self._h_sp = self._ccs(hr, hc, nvar, nvar, coo_matrix)
        # constraints, raw order: [gap blocks (H, nz, nw)], [-I (H, nz)], [con blocks (H, ng, nw)]
        ii, jj = np.meshgrid(np.arange(nz), np.arange(nw), indexing="ij")
        gr = (row0[:, None, None] + ii[None]).ravel()
        gc = (col0[:, None, None] + jj[None]).ravel()
        ir = (row0[:, None] + np.arange(nz)[None]).ravel()
        ic = (col0[:, None] + nw + np.arange(nz)[None]).ravel()
        ii, jj = np.meshgrid(np.arange(ng), np.arange(nw), indexing="ij")
        cr = (row0[:, None, None] + nz + ii[None]).ravel()
        cc = (col0[:, None, None] + jj[None]).ravel()
        rows = np.concatenate([gr, ir, cr])
        cols = np.concatenate([gc, ic, cc])
        self._a_perm, self._a_sp = self._ccs(rows, cols, nrow, nvar, coo_matrix)
        # the constant parts: the v -> v_prev copy in the gap blocks and the -I
        self._gap = np.zeros((H, nz, nw))
        self._gap[:, nx:, nz:] = np.eye(nu)
        self._con = np.zeros((H, ng, nw))
        self._hraw = np.zeros((H, nw, nw))
        self._a_raw = np.empty(rows.size)
        self._n_gap = self._gap.size
        self._a_raw[self._n_gap : self._n_gap + H * nz] = -1.0
        self._nvar, self._nrow, self._nz, self._nw = nvar, nrow, nz, nw
        is_gap = np.zeros(nrow, dtype=bool)
        for k in range(H):
            is_gap[row0[k] : row0[k] + nz] = True
        self._is_gap = is_gap
        # absolute tolerances: the gradient is O(1e2) in these scales; tighter ones stall on
        # the +-1e8 boxes the CasADi interface puts on every free variable
        opts = {
            "mode": "speed",
            "iter_max": 50,
            "res_g_max": 1e-6,
            "res_b_max": 1e-6,
            "res_d_max": 1e-6,
            "res_m_max": 1e-6,
        }
        nxv = [nz] * (H + 1)
        self.qp = ca.conic(
            "radopt_nmpc_qp",
            "hpipm",
            {"h": self._h_sp, "a": self._a_sp},
            {
                "N": H,
                "nx": nxv,
                "nu": [nu] * H + [0],
                "ng": [ng] * H + [0],
                "hpipm": opts,
                "error_on_fail": False,
                "print_problem": False,
            },
        )
        self._qbuf, self._qeval = self.qp.buffer()
        names = self.qp.name_in()
        self._q_in = {}
        for i, nm in enumerate(names):
            a = np.zeros(self.qp.sparsity_in(i).nnz())
            self._q_in[nm] = a
            self._qbuf.set_arg(i, memoryview(a))
        self._q_out = {}
        for i, nm in enumerate(self.qp.name_out()):
            a = np.zeros(self.qp.sparsity_out(i).nnz())
            self._q_out[nm] = a
            self._qbuf.set_res(i, memoryview(a))

    def _qp_stats(self) -> dict:
        """Stats of the last buffered HPIPM call (the buffer holds its own memory)."""
        for mem in (1, 0):
            try:
                return dict(self.qp.stats(mem))
            except RuntimeError:
                continue
        return {}

    @staticmethod
    def _ccs(rows, cols, nrow, ncol, coo_matrix):
        """CasADi sparsity of (rows, cols) and the permutation raw -> column-compressed."""
        ids = np.arange(rows.size, dtype=float) + 1.0
        M = coo_matrix((ids, (rows, cols)), shape=(nrow, ncol)).tocsc()
        M.sort_indices()
        if M.nnz != rows.size:
            raise RuntimeError("duplicate entries in the QP sparsity")
        perm = (M.data - 1.0).astype(np.int64)
        sp = ca.Sparsity(nrow, ncol, M.indptr.tolist(), M.indices.tolist())
        return perm, sp

    def structured_qp_solve(self, v0, P, lb, ub) -> tuple[np.ndarray, SolveStatus, dict]:
        """Solve the multiple-shooting QP by HPIPM: (dv, status, info)."""
        b = self._evaluate_stages(v0, P)
        H, nu, nx = self.H, self.nu, self.model.nx
        nz, nw = self._nz, self._nw
        Hb = self._hraw
        Hb[:, :nx, :nx] = b["Qxx"]
        Hb[:, nx:nz, nx:nz] = b["Qpp"]
        Hb[:, nz:, :nx] = b["Svx"]
        Hb[:, :nx, nz:] = b["Svx"].transpose(0, 2, 1)
        Hb[:, nz:, nx:nz] = b["Svp"]
        Hb[:, nx:nz, nz:] = b["Svp"].T
        Hb[:, nz:, nz:] = b["R"]
        self._gap[:, :nx, :nx] = b["A"]
        self._gap[:, :nx, nz:] = b["B"]
        self._con[:, :, :nx] = b["Gx"]
        self._con[:, :, nz:] = b["Gv"]
        a_raw = self._a_raw
        a_raw[: self._n_gap] = self._gap.ravel()
        a_raw[self._n_gap + H * nz :] = self._con.ravel()
        qi = self._q_in
        qi["h"][:] = Hb.ravel()[self._h_perm]
        qi["a"][:] = a_raw[self._a_perm]
        gvec = np.zeros(self._nvar)
        gw = gvec[: H * nw].reshape(H, nw)
        gw[:, :nx] = b["qx"]
        gw[:, nx:nz] = b["qp"]
        gw[:, nz:] = b["rv"]
        qi["g"][:] = gvec
        lbx = np.full(self._nvar, -np.inf)
        ubx = np.full(self._nvar, np.inf)
        lw, uw = lbx[: H * nw].reshape(H, nw), ubx[: H * nw].reshape(H, nw)
        lw[0, :nz] = 0.0  # z_0: the measured state and the previous command, fixed
        uw[0, :nz] = 0.0
        lw[:, nz:] = (lb - v0).reshape(H, nu)
        uw[:, nz:] = (ub - v0).reshape(H, nu)
        qi["lbx"][:], qi["ubx"][:] = lbx, ubx
        gv = b["g"].ravel()
        lba = np.zeros(self._nrow)
        uba = np.zeros(self._nrow)
        lba[~self._is_gap] = self._lbg - gv
        uba[~self._is_gap] = self._ubg - gv
        qi["lba"][:], qi["uba"][:] = lba, uba
        self._qeval()
        st = self._qp_stats()
        ok = bool(st.get("success", False))
        sol = self._q_out["x"][: H * nw].reshape(H, nw)
        dv = sol[:, nz:].ravel()
        info = {"qp_iterations": int(st.get("iter_count", 0))}
        if ok and np.all(np.isfinite(dv)):
            return dv, SolveStatus.OPTIMAL, info
        info["qp_return_status"] = str(st.get("return_status", ""))
        return dv, SolveStatus.FAILED if not np.all(np.isfinite(dv)) else _hpipm_status(st), info

    def ipm_solve(self, v0, P, lb, ub, blocks: dict | None = None):
        """The constrained QP by the Riccati interior point (radopt.mpc.qp_ipm): (dv, status,
        info)."""
        b = self._evaluate_stages(v0, P) if blocks is None else blocks
        H, nu = self.H, self.nu
        lv = (lb - v0).reshape(H, nu)
        uv = (ub - v0).reshape(H, nu)
        lg = self._lbg.reshape(H, -1)
        ug = self._ubg.reshape(H, -1)
        r = qp_ipm.solve_stage_qp(b, lv, uv, lg, ug, self.riccati_factor, self.riccati_rhs)
        info = {
            "qp_iterations": r.iterations,
            "qp_mu": r.mu,
            "qp_primal_residual": r.primal_residual,
            "qp_dual_residual": r.dual_residual,
            "qp_violation": r.violation,
        }
        if not np.all(np.isfinite(r.dv)):
            return r.dv.ravel(), SolveStatus.FAILED, info
        if r.converged:
            return r.dv.ravel(), SolveStatus.OPTIMAL, info
        # out of iterations: usable only if the linearised limits hold (to IPM_USABLE_VIOLATION
        # of their bounds' scale); an iterate that still breaks a dT, power or Knudsen row is
        # not applied
        gb = np.concatenate([lg.ravel(), ug.ravel()])
        gb = gb[np.abs(gb) < qp_ipm.INF]  # the finite bounds
        scale = 1.0 + np.abs(gb).max(initial=0.0)
        near = r.violation <= IPM_USABLE_VIOLATION * scale
        return r.dv.ravel(), SolveStatus.INACCURATE if near else SolveStatus.NOT_CONVERGED, info

    def _constrained_route(self) -> str:
        if self.qp_solver != "auto":
            return self.qp_solver
        if not self._pair_sparse:  # the condensed route relies on the pair structure
            return "ipm"
        return "condensed" if self.H <= AUTO_CONDENSED_MAX_HORIZON else "ipm"

    @property
    def build_info(self) -> dict:
        """How this controller was built, for a run's summary ("controller_build"): whether the
        stage function is compiled (else why not: codegen_note), the compile time, s, and
        whether the library came from the cache; the constrained QP's route."""
        return {
            "stage_compiled": bool(self.compiled),
            "codegen_note": self.codegen_note,
            "compile_s": float(self.compile_s),
            "library_cached": bool(self.compile_cached),
            "constrained_qp": self._constrained_route(),
        }

    def _rti_step(self, v0, P, lb, ub, info: dict) -> tuple[np.ndarray, SolveStatus]:
        ctx = _one_thread() if self._single_thread else nullcontext()
        with ctx:
            dv, b = None, None
            status = SolveStatus.OPTIMAL
            if self.riccati_first:
                dv, rinfo = self.riccati_step(v0, P, lb, ub)
                b = self._last_blocks
                info.update(rinfo)
            route = self._constrained_route()
            if dv is not None:
                pass
            elif route == "hpipm":
                dv, status, qinfo = self.structured_qp_solve(v0, P, lb, ub)
                info.update(qinfo)
            elif route == "ipm":
                dv, status, qinfo = self.ipm_solve(v0, P, lb, ub, blocks=b)
                info.update(qinfo)
            else:
                Hm, f, Jg, bl, bu = self.condensed_qp(v0, P, lb, ub, blocks=b)
                dv, status, qinfo = screened_daqp(Hm, f, Jg, bl, bu, self.screen)
                info.update(qinfo)
        v = np.clip(v0 + np.asarray(dv), lb, ub) if status.usable else v0
        return v, status


def pair_sparse(sp: ca.Sparsity, m: AttitudeModel) -> bool:
    """True if the thermal rows of d x_k+1 / d(x_k, v_k) (sparsity sp) see only their own pair.

    Row Ta_i or Tb_i may depend on Ta_i, Tb_i and the pair's current v_i, nothing else: the
    structure the condensed route relies on.
    """
    lay, n, nx = m.layout, m.n_pairs, m.nx
    rows, cols = (np.asarray(a) for a in sp.get_triplet())
    pair_of = np.full(nx + m.nu, -1)
    pair_of[np.arange(nx)[lay.T_a]] = np.arange(n)
    pair_of[np.arange(nx)[lay.T_b]] = np.arange(n)
    pair_of[nx : nx + n] = np.arange(n)
    thermal = (rows < nx) & (pair_of[rows] >= 0)
    return bool(np.all(pair_of[cols[thermal]] == pair_of[rows[thermal]]))


def _riccati_forward(K, kf, A, B) -> tuple[np.ndarray, np.ndarray]:
    """The forward pass: dv_k = K_k z_k + kf_k, z_0 = 0, z_k+1 = (A_k dx_k + B_k dv_k, dv_k)."""
    H, nu = kf.shape
    nx = A.shape[1]
    dv = np.empty((H, nu))
    dx = np.zeros((H, nx))
    z = np.zeros(nx + nu)
    for k in range(H):
        dv[k] = K[k] @ z + kf[k]
        dx[k] = z[:nx]
        z[:nx] = A[k] @ z[:nx] + B[k] @ dv[k]
        z[nx:] = dv[k]
    return dv, dx


def _chol_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Solve (L L') X = B with L lower triangular."""
    from scipy.linalg import solve_triangular

    Y = solve_triangular(L, B, lower=True, check_finite=False)
    return solve_triangular(L.T, Y, lower=False, check_finite=False)


def screened_daqp(Hm, f, A, bl, bu, screen: float | None = 0.5):
    """DAQP on min 1/2 d'Hm d + f'd, bl <= [d; A d] <= bu, general rows screened.

    DAQP's set-up is O(rows x n^2); most rows (dT, power, Kn along the horizon) are far from
    their bounds. Only rows within `screen` (scaled units) of a bound at d = 0 are passed;
    the solution is checked against all rows and the violated ones added until none is: the
    result is the full QP's solution (a relaxation's minimiser that is feasible is optimal).
    screen None passes every row.
    """
    import daqp

    n = f.size
    lo, hi = bl[n:], bu[n:]
    if screen is None:
        keep = np.ones(lo.size, dtype=bool)
    else:
        keep = (lo > -screen) | (hi < screen)
    rounds = 0
    while True:
        rounds += 1
        rows = np.flatnonzero(keep)
        b_u = np.concatenate([bu[:n], hi[rows]])
        b_l = np.concatenate([bl[:n], lo[rows]])
        dv, _, flag, qinfo = daqp.solve(
            np.ascontiguousarray(Hm),
            f,
            np.ascontiguousarray(A[rows]),
            b_u,
            b_l,
            np.zeros(b_u.size, dtype=np.int32),
        )
        status = status_from_daqp(flag)
        info = {"qp_iterations": int(qinfo.get("iterations", 0)), "qp_rows": int(rows.size)}
        if not status.usable or keep.all():
            break
        Ad = A[~keep] @ np.asarray(dv)
        tol = 1e-9 * (1.0 + np.abs(Ad))
        bad = (Ad > hi[~keep] + tol) | (Ad < lo[~keep] - tol)
        if not bad.any():
            break
        keep[np.flatnonzero(~keep)[bad]] = True
    info["qp_rounds"] = rounds
    return np.asarray(dv), status, info


def _hpipm_status(stats: dict) -> SolveStatus:
    """HPIPM's outcome in radopt's vocabulary (max iterations: not converged)."""
    rs = str(stats.get("return_status", "")).lower()
    if "max" in rs and "iter" in rs:
        return SolveStatus.NOT_CONVERGED
    if "min_step" in rs or "step" in rs:
        return SolveStatus.INACCURATE
    return SolveStatus.FAILED
