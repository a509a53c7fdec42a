"""Structure-exploiting full NMPC ("full-ms"): the same NLP as radopt.mpc.nmpc.FullNMPC.

Same cost terms, constraints, settings (NmpcSettings), current box, power guard and
residual-torque observer as FullNMPC (it is a subclass; the interval's terms come from the
one shared `stage_terms`), the same Gauss-Newton real-time iteration (one QP per step,
linearised along the rollout of the shifted previous plan from the measured state), but:

- one CasADi stage function (x_k, v_k, v_k-1, reference) -> (x_k+1, the interval's
  residuals and constraints, their Jacobians) evaluated over the horizon by `mapaccum`
  (serial): set-up and memory are O(1) and O(N) in the horizon, not O(N^2);
  optionally compiled to C (`codegen=True`: CasADi code generation + the system C compiler,
  cached on disk under the user's cache dir; falls back to the CasADi VM if no compiler);
- the QP keeps the stage structure (multiple-shooting form in the increments, state
  z_k = (x_k, v_k-1) so the current-rate term is a stage cost): solved by HPIPM (CasADi's
  conic plugin, Riccati-based interior point, O(N)), or condensed numerically from the stage
  Jacobians and solved by DAQP (`qp="condensed"`, the same dense QP as FullNMPC);
- only the 9 attitude/rate residuals of a stage depend on the state; the current terms have
  constant Jacobians, so their Gauss-Newton blocks are computed once;
- the thermal blocks of the stage sensitivities are diagonal by pair (a pair's two vane
  temperatures depend on that pair's current only): the condensed route propagates them as
  two numbers per pair and interval;
- single-threaded inside a step (BLAS limited to one thread around the linear algebra).

Since the linearisation is along the rollout (no gaps), the multiple-shooting QP is the
condensed QP of FullNMPC with the states kept: same solution (tests/test_nmpc_structured.py).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
from contextlib import nullcontext
from pathlib import Path

import casadi as ca
import numpy as np

from radopt.dynamics.integrators import rk4_step
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.mpc.nmpc import FullNMPC, NmpcSettings, model_param_vector, stage_terms
from radopt.status import SolveStatus, status_from_daqp

QP_SOLVERS = ("hpipm", "condensed")
N_REF = 11  # q_ref (4), w_ref (3), attitude weight (1), residual torque (3)
N_STATE_RES = 9  # attitude (3), rate (3), rate cap (3): the residuals that see the state


def cache_dir() -> Path:
    """Where compiled stage functions are kept ($RADOPT_CACHE, else the user's cache dir)."""
    env = os.environ.get("RADOPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "radopt" / "nmpc"


def compile_function(f: ca.Function, flags: tuple[str, ...] = ("-O1",)) -> ca.Function | None:
    """f compiled to C by the system compiler (cached by the source's hash); None without one.

    The generated source is hashed with the flags, so a changed model or setting compiles
    again and an unchanged one loads the shared library left by an earlier run.
    """
    import shutil
    import tempfile

    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        name = f"{f.name()}.c"
        cg = ca.CodeGenerator(name, {"with_header": False})
        cg.add(f)
        cg.generate(tmp + os.sep)
        src = Path(tmp, name).read_text()
    key = hashlib.sha256((src + " ".join(flags) + ca.__version__).encode()).hexdigest()[:16]
    d = cache_dir()
    lib = d / f"{f.name()}_{key}.so"
    if not lib.is_file():
        d.mkdir(parents=True, exist_ok=True)
        c_file = d / f"{f.name()}_{key}.c"
        c_file.write_text(src)
        tmp_lib = lib.with_suffix(f".{os.getpid()}.tmp")
        r = subprocess.run(
            [cc, *flags, "-fPIC", "-shared", str(c_file), "-o", str(tmp_lib), "-lm"],
            capture_output=True,
            text=True,
            check=False,
        )
        if r.returncode != 0:
            return None
        os.replace(tmp_lib, lib)  # atomic: a concurrent run sees the whole library or none
    return ca.external(f.name(), str(lib))


def _single_thread():
    """Context that keeps BLAS/OpenMP on one thread (a no-op without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency of scikit/scipy
        return nullcontext()
    return threadpool_limits(1)


class StructuredNMPC(FullNMPC):
    """Full thermal NMPC (RTI) with stage-wise derivatives and a structured QP ("full-ms").

    qp: "hpipm" (default; CasADi's HPIPM plugin, linear in the horizon) or "condensed"
    (numerical condensing from the stage Jacobians + DAQP). codegen: compile the stage
    function to C (cached; the CasADi VM if no compiler is found).
    """

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        settings: NmpcSettings,
        control_dt_s: float | None = None,
        qp: str = "condensed",
        codegen: bool = False,
        hpipm_options: dict | None = None,
        single_thread: bool = True,
        screen: float | None = 0.5,
        riccati_first: bool = True,
    ) -> None:
        if qp not in QP_SOLVERS:
            raise ValueError(f"qp must be one of {QP_SOLVERS}, got {qp!r}")
        if qp == "hpipm" and not ca.has_conic("hpipm"):
            qp = "condensed"
        self.qp_solver, self.codegen = qp, codegen
        self._hpipm_options = hpipm_options or {}
        self._single_thread = single_thread
        self.screen = screen
        self.riccati_first = riccati_first
        super().__init__(model, params, settings, mode="rti", control_dt_s=control_dt_s)
        self.name = "full-ms"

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
        pv = model_param_vector(self.params, d_res)
        Phi = rk4_step(m.f, m.nx, m.nu, m.np, s.substeps)
        xn, res, g, lbg, ubg = stage_terms(m, s, Phi, x, v, vp, pv, qrc, wr, wq)
        ra = ca.vertcat(*res[:3])  # the residuals that depend on the state
        rc = ca.vertcat(*res[3:])  # current and current-rate: linear in (v, v_prev)
        gs = ca.vertcat(*g)
        xv = ca.vertcat(x, v)
        outs = [
            xn,
            ra,
            ca.densify(ca.jacobian(ra, xv)),
            gs,
            ca.densify(ca.jacobian(gs, xv)),
            ca.densify(ca.jacobian(xn, xv)),
        ]
        stage = ca.Function("radopt_nmpc_stage", [x, v, vp, ref], outs)
        # the current terms' Jacobians are constant: computed once
        jc = ca.Function("jc", [v, vp], [ca.jacobian(rc, v), ca.jacobian(rc, vp)])
        Cv, Cp = (np.asarray(a.full()) for a in jc(np.zeros(nu), np.zeros(nu)))
        self._Cv, self._Cp = Cv, Cp
        self.n_stage_res, self.ng_stage = int(ra.numel()) + int(rc.numel()), int(gs.numel())
        self.ng = self.ng_stage * H
        self._lbg, self._ubg = np.tile(lbg, H), np.tile(ubg, H)
        self.compiled = False
        if self.codegen:  # the stage alone: one library for every horizon
            c = compile_function(stage)
            if c is not None:
                stage, self.compiled = c, True
        self.stage = stage
        acc = stage.mapaccum("radopt_nmpc_horizon", H)
        self.F = acc
        # zero-copy buffers: inputs x0, V (nu, H), V_prev (nu, H), ref (N_REF, H)
        self._buf, self._eval = acc.buffer()
        self._x0_in = np.zeros(nx)
        self._V_in = np.zeros(nu * H)
        self._Vp_in = np.zeros(nu * H)
        self._ref_in = np.zeros(N_REF * H)
        for i, a in enumerate((self._x0_in, self._V_in, self._Vp_in, self._ref_in)):
            self._buf.set_arg(i, memoryview(a))
        self._outs = [np.zeros(acc.sparsity_out(i).nnz()) for i in range(acc.n_out())]
        for i, o in enumerate(self._outs):
            self._buf.set_res(i, memoryview(o))
        self._set_current_cap()
        if self.qp_solver == "hpipm":
            self._build_hpipm()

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
        self._ref_in[:] = np.tile(np.concatenate([P[nx : nx + 8], P[nx + 8 + nu :]]), H)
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
    def condensed_qp(self, v0, P, lb, ub):
        """The condensed QP (FullNMPC's) built from the stage blocks: (H, f, A, bl, bu).

        States are eliminated through the stage sensitivities dx_k/dv_j, propagated as
        dx_k+1 = A_k dx_k + B_k dv_k; the thermal part of A_k is diagonal by pair (2x2 per pair),
        so it is propagated as such, and only the 7 attitude/rate rows are dense.
        """
        b = self._evaluate_stages(v0, P)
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
        dv = np.empty((H, nu))
        dx = np.zeros((H, nx))
        z = np.zeros(nz)
        for k in range(H):
            dv[k] = K[k] @ z + kf[k]
            dx[k] = z[:nx]
            z = np.concatenate([b["A"][k] @ z[:nx] + b["B"][k] @ dv[k], dv[k]])
        return dv, dx

    def riccati_step(self, v0, P, lb, ub) -> tuple[np.ndarray | None, dict]:
        """Riccati solution if it violates no bound and no linearised constraint, else None.

        A convex QP's unconstrained minimiser that is feasible is its solution, so this is
        exact whenever it is returned; otherwise the caller solves the constrained QP.
        """
        b = self._evaluate_stages(v0, P)
        self._last_blocks = b
        dv, dx = self.riccati_solve(b)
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
        opts.update(self._hpipm_options)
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

    def _rti_step(self, v0, P, lb, ub, info: dict) -> tuple[np.ndarray, SolveStatus]:
        ctx = _single_thread() if self._single_thread else nullcontext()
        with ctx:
            dv = None
            if self.riccati_first:
                dv, rinfo = self.riccati_step(v0, P, lb, ub)
                info.update(rinfo)
                status = SolveStatus.OPTIMAL
            if dv is not None:
                pass
            elif self.qp_solver == "hpipm":
                dv, status, qinfo = self.structured_qp_solve(v0, P, lb, ub)
                info.update(qinfo)
            else:
                Hm, f, Jg, bl, bu = self.condensed_qp(v0, P, lb, ub)
                dv, status, qinfo = screened_daqp(Hm, f, Jg, bl, bu, self.screen)
                info.update(qinfo)
        v = np.clip(v0 + np.asarray(dv), lb, ub) if status.usable else v0
        return v, status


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
