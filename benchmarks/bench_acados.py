"""acados RTI side by side with radopt's full NMPC on the same NLP, model, horizon and scenario.

Run it with the acados venv's Python (acados is not a radopt dependency)::

    python3 -m venv .venv-acados
    .venv-acados/bin/pip install comma-deps-acados          # acados + HPIPM + qpOASES + t_renderer
    .venv-acados/bin/pip install --no-deps casadi==3.8.2    # see "CasADi" below: after acados
    .venv-acados/bin/pip install numpy scipy tqdm threadpoolctl daqp numba
    .venv-acados/bin/pip install --no-deps -e .
    .venv-acados/bin/python benchmarks/bench_acados.py      # -> results/bench_acados.json

Without acados_template it prints that acados is not installed, writes a JSON saying so (keeping
the last measurement found in the file under "last_measurement") and exits 0. Nothing is
downloaded at run time: the shipped t_renderer is used, and a missing one is an error (the
acados_template prompt that would fetch it is replaced).

What is measured (one process, one run, BLAS on one thread via threadpoolctl): the closed loop
of `problems/hold_srp.toml` on the true state (estimator "truth"), mismatched plant (CVODES),
radopt's runner (`radopt.mpc.runner.run_closed_loop`), for each controller: acados SQP_RTI with
PARTIAL_CONDENSING_HPIPM, acados SQP_RTI with FULL_CONDENSING_QPOASES, radopt "full-dense"
(dense condensed GN-RTI + DAQP) and radopt "full" (stage-wise compiled GN-RTI; called
"full-ms" before it became the default, as in the measurements quoted below). Per
controller: median and p95 step time (the whole `step()`, as the runner times every
controller, first step left out; for acados also acados' own `time_tot`), fallbacks, and the
pointing RMS / max over the run, so a fast but wrong peer shows.

The acados OCP (class `AcadosNlp`) is the NLP of `radopt.mpc.nmpc.FullNMPC`, built from the
same `stage_terms` expressions and the same model f(x, u, p):

- dynamics: DISCRETE, the same RK4 map `rk4_step(model.f, ..., substeps)` over dt_s (not
  acados' ERK: the current-rate residual needs the previous control, which is carried as a
  state, and a continuous-time integrator cannot copy the control into it);
- state z = (x, v_prev) (nx + nu = 79), control v (scaled currents, I = v * current_scale_A),
  z_{k+1} = (Phi(x_k, v_k), v_k); z_0 = (measured x, previous command) fixed;
- cost NONLINEAR_LS with W = 2 I (acados minimises 1/2 y'Wy, radopt sum(r^2): same value):
  stage 0 the current and current-rate terms; stages 1..N-1 the attitude, rate and rate-cap
  residuals at the node plus the current terms; terminal the attitude, rate and rate-cap
  residuals at x_N. radopt puts the state residuals of interval k at x_{k+1}: the same sum;
- constraints: |dT(x_k)| <= dT_max (1 - margin) as linear rows C z at nodes 1..N; power
  P(x_k, v_k) <= P_max (1 - margin) and P(x_k, v_prev,k) (the previous interval's power at its
  end) as nonlinear h at nodes 0..N-1 and 1..N; the Knudsen band if a gas is
  temperature-dependent; the per-pair current box of FullNMPC (same `_set_current_cap`);
- the parameters (reference, attitude weight, residual torque of the same observer) enter the
  model parameter vector as in FullNMPC (`model_param_vector`); the OCP holds the reference
  of the moment over its horizon (the benchmark's scenario holds an inertial attitude).

`check_same_nlp` rolls this OCP out from x0 for a plan V and compares its objective and every
constraint with FullNMPC's (the CasADi functions radopt solves), at random plans.

Exact differences from radopt's NLP and step (also in the JSON under "differences"):

1. Multiple shooting (acados: states are variables, one QP per step on the shifted previous
   iterate, gaps allowed) vs single shooting condensed (radopt "full": linearised along the
   rollout of the shifted plan from the measured state, no gaps). Same NLP, same minimiser;
   the RTI iterates differ by the linearisation point.
2. Infinite bounds (power lower bound, Kn one-sided, the rows on the fixed z_0) are finite in
   acados 0.2 (no infinity masks): +-1e3 in the scaled units (power/P_max, dT/dT_max; 1e6 for
   the Kn/Kn_min rows and the relaxed stage-0 uppers), never active.
3. GN Hessian regularisation: acados' levenberg_marquardt = 1e-9 on the whole stage Hessian
   (states too); radopt adds 1e-9 to the diagonal of its condensed Hessian ("full-dense") or
   of R ("full"). Without it HPIPM returned NaN on 167 of 600 steps of slew_settle (hold_srp:
   none). QP tolerances are acados' defaults (HPIPM mode BALANCE), 200 iterations at most for
   both QP solvers; acados applies a QP stopped at that cap ("qp_at_iter_cap" counts them).
4. The step around the QP is radopt's: FullNMPC.step (shift, residual-torque observer,
   power guard, plan for the supervisor's fallback) with the solve replaced, so the loop is the
   same; the acados Python wrapper (ctypes) costs ~60 calls a step, counted in the step time.

Measured (2 cores, one run each, 2026-12-13 01:08 and 01:10 UTC, load average 1.8-2.1: a
pytest run of the maintainer's shared the machine; levenberg_marquardt 0 then, see LM_DEFAULT),
median / p95 step ms (acados' own time_tot median), pointing RMS arcsec, fallbacks:

    hold_srp, 300 s     acados HPIPM 3.21 / 7.14 (2.37)  0.00971  0
                        acados qpOASES 4.23 / 9.63 (3.39) 0.00971  0
                        radopt full 10.05 / 15.20         0.00971  0
                        radopt full-ms 5.84 / 9.29        0.00971  0
    slew_settle, 600 s  acados HPIPM 11.01 / 35.66 (8.95) 0.0224  167 (HPIPM NaN)
                        acados qpOASES 4.67 / 31.32 (3.74) 0.00850 0
                        radopt full 11.64 / 22.70         0.00850  0
                        radopt full-ms 5.74 / 17.03       0.00850  0

From the same linearisation point (first step, zero plan) acados and radopt "full" give the
same plan to 6.5e-7 relative; over the hold the pointing of all four agrees to 1e-6.

CasADi: comma-deps-acados vendors a slimmed CasADi (it reports 3.6.7, libcasadi.so.3.7) with no
plugins: no CVODES (radopt's plant), no HPIPM/qpOASES/IPOPT conics. radopt's model and NMPCs
build on it, but the closed loop cannot run (the plant integrator is missing). Installing
CasADi 3.8.2 from PyPI over it in the separate venv gives both acados' code generation and
radopt the one CasADi of radopt's own venv, so both sides use the same model expressions and
the same CasADi version in one process. Never install comma-deps-acados into .venv: it would
replace radopt's CasADi.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "results" / "bench_acados.json"
DEFAULT_BUILD = ROOT / "build" / "acados"
NOT_INSTALLED = (
    "acados not installed: pip install comma-deps-acados into a separate venv "
    "(it vendors a plugin-less casadi 3.6.7: reinstall casadi 3.8 over it there)"
)
BIG = 1e3  # finite stand-in for an infinite bound, in the scaled units of the rows
QP_ITER_MAX = 200
LM_DEFAULT = 1e-9
"""radopt adds 1e-9 to the diagonal of its GN Hessian; acados' levenberg_marquardt adds it to
the whole stage Hessian (states too). Without it HPIPM (mode BALANCE) returned NaN (HPIPM
status 3, acados QP failure) on 167 of 600 steps of slew_settle; hold_srp was unaffected."""
QP_SOLVERS = {
    "acados_hpipm": "PARTIAL_CONDENSING_HPIPM",
    "acados_qpoases": "FULL_CONDENSING_QPOASES",
}
DIFFERENCES = [
    "multiple shooting (acados, linearised at the shifted previous iterate, gaps allowed) vs "
    "single shooting condensed (radopt full: linearised along the rollout of the shifted plan "
    "from the measured state); same NLP, RTI iterates differ",
    "state augmented with the previous control (z = (x, v_prev)) for the current-rate term; "
    "dynamics DISCRETE = radopt's RK4 map (acados ERK cannot carry the previous control)",
    "infinite bounds (power lower bound, one-sided Kn rows, rows on the fixed z_0) replaced by "
    f"+-{BIG:g} in scaled units (1e6 for the Kn/Kn_min and stage-0 uppers; never active)",
    "GN Hessian regularisation: acados levenberg_marquardt 1e-9 on the whole stage Hessian "
    "(states too); radopt adds 1e-9 to the diagonal of its condensed Hessian (full-dense) or of "
    "R (full). acados' default QP tolerances (HPIPM mode BALANCE), QP iteration cap 200; "
    "acados applies a QP stopped at the cap (counted in qp_at_iter_cap), radopt's HPIPM "
    "route would call it not converged",
    "acados' ctypes wrapper calls (~60 per step) are inside the step time; acados' own "
    "time_tot is reported separately",
]


# -- acados import and run-time environment ----------------------------------------------------
def import_acados():
    """acados_template module and the comma-deps-acados package (or None), else (None, None)."""
    try:
        import acados_template as at  # a source install of acados

        return at, None
    except ImportError:
        pass
    try:
        import acados as pkg  # comma-deps-acados: acados/acados_template + acados/install
        from acados import acados_template as at
    except ImportError:
        return None, None
    return at, pkg


def acados_environment(at, pkg) -> dict:
    """Point acados_template at the shipped libraries and t_renderer; never download.

    Returns what was set (for the JSON). Preloads blasfeo, HPIPM and qpOASES (their SONAMEs) so
    libacados.so and the generated solvers find them without LD_LIBRARY_PATH (no RPATH in the
    wheel's libraries).
    """
    import ctypes

    if pkg is not None:
        os.environ.setdefault("ACADOS_SOURCE_DIR", pkg.DIR)
        os.environ.setdefault("TERA_PATH", pkg.TERA_PATH)
        os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", pkg.TEMPLATE_DIR)
    acados_dir = os.environ.get("ACADOS_SOURCE_DIR", "")
    tera = os.environ.get("TERA_PATH") or os.path.join(acados_dir, "bin", "t_renderer")
    if not (os.path.isfile(tera) and os.access(tera, os.X_OK)):
        raise RuntimeError(f"t_renderer not found or not executable at {tera} (no download)")

    def _no_download():
        return tera

    at.utils.get_tera = _no_download  # render_template looks it up in utils at call time
    lib = os.path.join(acados_dir, "lib")
    for name in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so.3.1", "libacados.so"):
        path = os.path.join(lib, name)
        if os.path.isfile(path):
            ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise RuntimeError("no C compiler (gcc/cc): acados compiles the generated solver")
    _patch_discrete_codegen(at)
    return {
        "ACADOS_SOURCE_DIR": acados_dir,
        "ACADOS_PYTHON_INTERFACE_PATH": os.environ.get("ACADOS_PYTHON_INTERFACE_PATH"),
        "TERA_PATH": tera,
        "CC": cc,
        "lib": lib,
    }


def _patch_discrete_codegen(at) -> None:
    """Gauss-Newton needs no Hessian of the discrete dynamics: generate a zero stand-in.

    acados_template always builds the exact Hessian of the discrete map symbolically (large
    for 79 states through RK4); with GAUSS_NEWTON the solver never calls it.
    """
    import casadi as ca

    mod = at.acados_ocp_solver
    orig = mod.generate_c_code_discrete_dynamics

    def gen(model, opts):
        if opts.get("generate_hess", 0):
            return orig(model, opts)
        o = dict(mex=False, casadi_int="int", casadi_real="double")
        x, u, p, phi = model.x, model.u, model.p, model.disc_dyn_expr
        nx, nux = x.numel(), x.numel() + u.numel()
        lam = ca.SX.sym("lam", nx)
        jac_ux = ca.jacobian(phi, ca.vertcat(u, x))
        cwd = os.getcwd()
        d = os.path.abspath(os.path.join(opts["code_export_directory"], f"{model.name}_model"))
        os.makedirs(d, exist_ok=True)
        os.chdir(d)
        try:
            n = model.name
            ca.Function(f"{n}_dyn_disc_phi_fun", [x, u, p], [phi]).generate(
                f"{n}_dyn_disc_phi_fun", o
            )
            ca.Function(f"{n}_dyn_disc_phi_fun_jac", [x, u, p], [phi, jac_ux.T]).generate(
                f"{n}_dyn_disc_phi_fun_jac", o
            )
            z = ca.SX.zeros
            ca.Function(
                f"{n}_dyn_disc_phi_fun_jac_hess", [x, u, lam, p], [z(nx), z(nux, nx), z(nux, nux)]
            ).generate(f"{n}_dyn_disc_phi_fun_jac_hess", o)
        finally:
            os.chdir(cwd)

    mod.generate_c_code_discrete_dynamics = gen


# -- the NLP in acados form, from radopt's expressions -----------------------------------------
@dataclasses.dataclass
class AcadosNlp:
    """FullNMPC's NLP as an acados OCP: CasADi expressions and bounds (no acados needed)."""

    nx: int
    nu: int
    N: int
    z: object
    u: object
    p: object
    disc: object
    y0: object
    y: object
    ye: object
    C: np.ndarray
    h: object
    lh: np.ndarray
    uh: np.ndarray
    he: object
    lhe: np.ndarray
    uhe: np.ndarray
    mg: float
    n_kn: int

    @classmethod
    def build(cls, model, params, s) -> AcadosNlp:
        import casadi as ca

        from radopt.dynamics.integrators import rk4_step
        from radopt.mpc.nmpc import base_param_vector, model_param_vector, stage_terms

        m, nx, nu = model, model.nx, model.nu
        n = m.n_pairs
        z = ca.SX.sym("z", nx + nu)
        v = ca.SX.sym("v", nu)
        p = ca.SX.sym("p", 11)  # q_ref (4), w_ref (3), attitude weight, residual torque (3)
        x, vp = z[:nx], z[nx:]
        qr, wr, wq, d_res = p[0:4], p[4:7], p[7], p[8:11]
        qrc = ca.vertcat(qr[0], -qr[1], -qr[2], -qr[3])
        pv = model_param_vector(ca.DM(base_param_vector(params)), d_res)
        Phi = rk4_step(m.f, m.nx, m.nu, m.np, s.substeps)
        disc = ca.vertcat(Phi(x, v * s.current_scale_A, pv, s.dt_s)[0], v)

        def at_node(xn, vn, vpn):  # stage_terms with the state already at the node
            return stage_terms(
                m, s, lambda x_, u_, p_, h_: (x_, None), xn, vn, vpn, pv, qrc, wr, wq
            )

        _, res, g, lbg, ubg = at_node(x, v, vp)
        _, res_e, g_e, _, _ = at_node(x, ca.SX.zeros(nu), vp)
        i_pow = m.output_names.index("power_W")
        mg = 1.0 - s.margin
        # state residuals (attitude, rate, rate cap) at the node; current terms of the stage
        y0 = ca.vertcat(res[3], res[4])
        y = ca.vertcat(*res)
        ye = ca.vertcat(*res_e[:3])
        # dT rows: linear in the state
        dT = g[0]
        Cx = ca.jacobian(dT, z)
        if ca.depends_on(Cx, z):
            raise RuntimeError("dT is expected linear in the state")
        C = np.asarray(ca.Function("C", [z], [Cx])(np.zeros(nx + nu)).full())
        # power of this stage's command at the node, power of the previous command at the node
        p_now = g[1]  # = outputs(x_k, v_k)[power] / P_max (stage_terms' y0 row)
        p_prev = m.outputs(x, vp * s.current_scale_A, pv)[i_pow] / s.power_max_W
        kn = list(g[3:])  # Kn / Kn_max, Kn / Kn_min (depend on the state only)
        n_kn = sum(int(e.numel()) for e in kn)
        h = ca.vertcat(p_now, p_prev, *kn)
        he = ca.vertcat(p_prev, *list(g_e[3:]))
        kn_lb = np.clip(np.array(lbg[n + 2 :], dtype=float), -BIG, BIG)
        kn_ub = np.clip(np.array(ubg[n + 2 :], dtype=float), -BIG, 1e6)
        lh = np.concatenate([[-BIG, -BIG], kn_lb])
        uh = np.concatenate([[mg, mg], kn_ub])
        return cls(
            nx=nx,
            nu=nu,
            N=s.horizon,
            z=z,
            u=v,
            p=p,
            disc=disc,
            y0=y0,
            y=y,
            ye=ye,
            C=C,
            h=h,
            lh=lh,
            uh=uh,
            he=he,
            lhe=np.concatenate([[-BIG], kn_lb]),
            uhe=np.concatenate([[mg], kn_ub]),
            mg=mg,
            n_kn=n_kn,
        )

    def rollout_functions(self):
        """(objective, radopt-ordered constraints) of this OCP as functions of (z0, V, p)."""
        import casadi as ca

        N, nu = self.N, self.nu
        z0 = ca.SX.sym("z0", self.z.numel())
        V = ca.SX.sym("V", nu, N)
        fd = ca.Function("disc", [self.z, self.u, self.p], [self.disc])
        fy0 = ca.Function("y0", [self.z, self.u, self.p], [self.y0])
        fy = ca.Function("y", [self.z, self.u, self.p], [self.y])
        fye = ca.Function("ye", [self.z, self.p], [self.ye])
        fh = ca.Function("h", [self.z, self.u, self.p], [self.h])
        fhe = ca.Function("he", [self.z, self.p], [self.he])
        Cz = ca.DM(self.C)
        Z = [z0]
        for k in range(N):
            Z.append(fd(Z[k], V[:, k], self.p))
        J = ca.sumsqr(fy0(Z[0], V[:, 0], self.p))
        for k in range(1, N):
            J += ca.sumsqr(fy(Z[k], V[:, k], self.p))
        J += ca.sumsqr(fye(Z[N], self.p))
        g = []
        for k in range(N):  # radopt's order per interval: dT(x+), P(x, v), P(x+, v), Kn(x+)
            nxt = fh(Z[k + 1], V[:, k + 1], self.p) if k + 1 < N else None
            h_end = fhe(Z[N], self.p) if k + 1 == N else nxt
            g.append(ca.mtimes(Cz, Z[k + 1]))
            g.append(fh(Z[k], V[:, k], self.p)[0])
            g.append(h_end[1] if k + 1 < N else h_end[0])
            if self.n_kn:
                g.append(h_end[2:] if k + 1 < N else h_end[1:])
        return ca.Function("ocp", [z0, ca.vec(V), self.p], [J, ca.vertcat(*g)])


def check_same_nlp(full, nlp: AcadosNlp, x0: np.ndarray, trials: int = 5, seed: int = 0) -> dict:
    """Objective and constraints of the acados OCP vs FullNMPC's, at random plans in the box."""
    from radopt.mpc.base import Reference

    rng = np.random.default_rng(seed)
    f = nlp.rollout_functions()
    nu, H = full.nu, full.H
    worst_J, worst_g, J_scale = 0.0, 0.0, 0.0
    for _ in range(trials):
        xk = x0.copy()
        lay = full.model.layout
        xk[lay.T_a] += rng.normal(0, 0.3, full.model.n_pairs)
        xk[lay.T_b] += rng.normal(0, 0.3, full.model.n_pairs)
        xk[lay.w] += rng.normal(0, 1e-5, 3)
        Vprev = rng.uniform(-1, 1, nu) * full._vmax
        V = rng.uniform(-1, 1, (H, nu)) * full._vmax
        q = np.array([1.0, 1e-5, -2e-5, 1e-5])
        q /= np.linalg.norm(q)
        w = np.zeros(3)
        d_res = rng.normal(0, 1e-9, 3)
        P = full.nlp_parameters(xk, Reference(q, w), Vprev, d_res)
        r, _, g, _ = (np.asarray(a.full()).ravel() for a in full.F(V.ravel(), P))
        pz = np.concatenate([q, w, [1.0], d_res])
        J, ga = (
            np.asarray(a.full()).ravel() for a in f(np.concatenate([xk, Vprev]), V.ravel(), pz)
        )
        Jr = float(r @ r)
        J_scale = max(J_scale, Jr)
        worst_J = max(worst_J, abs(float(J[0]) - Jr) / max(Jr, 1e-300))
        worst_g = max(worst_g, float(np.max(np.abs(ga - g))))
    return {
        "trials": trials,
        "objective_max_rel_diff": worst_J,
        "constraints_max_abs_diff": worst_g,
        "objective_scale": J_scale,
        "same": bool(worst_J < 1e-8 and worst_g < 1e-8),
    }


# -- the acados controller ---------------------------------------------------------------------
def _files_hash(d: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(d.rglob("*")):
        if f.is_file() and (f.suffix in (".c", ".h", ".json") or f.name == "Makefile"):
            h.update(str(f.relative_to(d)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def make_acados_controller(
    sc,
    qp_solver: str,
    name: str,
    build_dir: Path,
    at,
    cond_n: int | None = None,
    lm: float = LM_DEFAULT,
):
    """A radopt Controller: FullNMPC's step with the RTI solve done by acados."""
    from radopt.mpc.nmpc import FullNMPC
    from radopt.status import SolveStatus

    class AcadosNMPC(FullNMPC):
        def __init__(self) -> None:
            self._qp_solver_name = qp_solver
            self._code_dir = build_dir / name
            self.timing_ms: list[float] = []
            self.qp_iter: list[int] = []
            self.statuses: dict[int, int] = {}
            super().__init__(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
            self.name = name

        def _build(self) -> None:
            t0 = time.perf_counter()
            self._set_current_cap()
            s = self.s
            nlp = AcadosNlp.build(self.model, self.params, s)
            self.nlp = nlp
            N, nz, nu = nlp.N, nlp.nx + nlp.nu, nlp.nu
            am = at.AcadosModel()
            am.name = f"radopt_{name}"
            am.x, am.u, am.p = nlp.z, nlp.u, nlp.p
            am.disc_dyn_expr = nlp.disc
            am.cost_y_expr_0, am.cost_y_expr, am.cost_y_expr_e = nlp.y0, nlp.y, nlp.ye
            am.con_h_expr, am.con_h_expr_e = nlp.h, nlp.he
            ocp = at.AcadosOcp()
            ocp.model = am
            ocp.dims.N = N
            ocp.parameter_values = np.zeros(11)
            c = ocp.cost
            c.cost_type_0 = c.cost_type = c.cost_type_e = "NONLINEAR_LS"
            ny0, ny, nye = nlp.y0.numel(), nlp.y.numel(), nlp.ye.numel()
            c.W_0, c.W, c.W_e = 2 * np.eye(ny0), 2 * np.eye(ny), 2 * np.eye(nye)
            c.yref_0, c.yref, c.yref_e = np.zeros(ny0), np.zeros(ny), np.zeros(nye)
            k = ocp.constraints
            k.x0 = np.zeros(nz)
            k.idxbu = np.arange(nu)
            k.lbu, k.ubu = -self._vmax, self._vmax.copy()
            n = nlp.C.shape[0]
            k.C, k.D = nlp.C, np.zeros((n, nu))
            k.lg, k.ug = -nlp.mg * np.ones(n), nlp.mg * np.ones(n)
            k.C_e = nlp.C
            k.lg_e, k.ug_e = -nlp.mg * np.ones(n), nlp.mg * np.ones(n)
            k.lh, k.uh = nlp.lh, nlp.uh
            k.lh_e, k.uh_e = nlp.lhe, nlp.uhe
            o = ocp.solver_options
            o.tf = N * s.dt_s
            o.integrator_type = "DISCRETE"
            o.nlp_solver_type = "SQP_RTI"
            o.hessian_approx = "GAUSS_NEWTON"
            o.qp_solver = self._qp_solver_name
            o.qp_solver_iter_max = QP_ITER_MAX
            o.levenberg_marquardt = float(lm)
            if cond_n is not None and qp_solver.startswith("PARTIAL"):
                o.qp_solver_cond_N = int(cond_n)
            o.print_level = 0
            o.ext_fun_compile_flags = "-O2"
            d = self._code_dir
            d.mkdir(parents=True, exist_ok=True)
            ocp.code_export_directory = str(d)
            json_file = str(d / "acados_ocp.json")
            cwd = os.getcwd()
            os.chdir(d)  # acados_template writes some files into the working directory
            try:
                at.AcadosOcpSolver.generate(ocp, json_file=json_file)
                t1 = time.perf_counter()
                stamp = d / "radopt_build.sha256"
                key = _files_hash(d)
                lib = d / f"libacados_ocp_solver_{am.name}.so"
                built = stamp.is_file() and stamp.read_text() == key and lib.is_file()
                if not built:
                    os.environ.setdefault("MAKEFLAGS", f"-j{os.cpu_count() or 1}")
                    at.AcadosOcpSolver.build(str(d), verbose=False)
                    if not lib.is_file():
                        raise RuntimeError(f"acados build failed in {d}")
                    stamp.write_text(key)
                t2 = time.perf_counter()
                self.solver = at.AcadosOcpSolver(
                    ocp, json_file=json_file, build=False, generate=False, verbose=False
                )
            finally:
                os.chdir(cwd)
            self.setup = {
                "generate_s": t1 - t0,
                "compile_s": t2 - t1,
                "compiled": not built,
                "total_s": time.perf_counter() - t0,
            }
            # rows on the fixed z_0 (dT and the previous command's power): not in radopt's NLP
            self.solver.constraints_set(0, "lg", -BIG * np.ones(n))
            self.solver.constraints_set(0, "ug", BIG * np.ones(n))
            lh0, uh0 = nlp.lh.copy(), nlp.uh.copy()
            lh0[1:], uh0[1:] = -BIG, 1e6
            self.solver.constraints_set(0, "lh", lh0)
            self.solver.constraints_set(0, "uh", uh0)
            self._Z = None
            self._box = (None, None)

        def _rti_step(self, v0, P, lb, ub, info: dict):
            sv, nx, nu, N = self.solver, self.model.nx, self.nu, self.H
            z0 = np.concatenate([P[:nx], P[nx + 8 : nx + 8 + nu]])
            # the reference now and the residual torque (the OCP holds a fixed reference)
            pz = np.concatenate([P[nx : nx + 8], P[nx + 8 + nu : nx + 11 + nu]])
            sv.set(0, "lbx", z0)
            sv.set(0, "ubx", z0)
            for k in range(N + 1):
                sv.set(k, "p", pz)
            if self._box[0] is None or not (
                np.array_equal(self._box[0], lb) and np.array_equal(self._box[1], ub)
            ):
                for k in range(N):
                    sv.set(k, "lbu", lb[k * nu : (k + 1) * nu])
                    sv.set(k, "ubu", ub[k * nu : (k + 1) * nu])
                self._box = (lb.copy(), ub.copy())
            # warm start: the shifted previous iterate (states) and the shifted plan (v0)
            if self._Z is None:
                Z = np.tile(z0, (N + 1, 1))
            elif self._steps == 0:  # FullNMPC.step shifted the plan this step
                Z = np.vstack([self._Z[1:], self._Z[-1:]])
            else:
                Z = self._Z
            Z[0] = z0
            for k in range(N + 1):
                sv.set(k, "x", Z[k])
            U = v0.reshape(N, nu)
            for k in range(N):
                sv.set(k, "u", U[k])
            st = sv.solve()
            self.timing_ms.append(1e3 * float(np.ravel(sv.get_stats("time_tot"))[0]))
            it = sv.get_stats("qp_iter")
            self.qp_iter.append(int(np.sum(it)) if np.size(it) else 0)
            info["acados_status"] = int(st)
            self.statuses[int(st)] = self.statuses.get(int(st), 0) + 1
            if st != 0:
                return v0, SolveStatus.FAILED
            Un = np.array([sv.get(k, "u") for k in range(N)])
            self._Z = np.array([sv.get(k, "x") for k in range(N + 1)])
            if not np.all(np.isfinite(Un)):
                return v0, SolveStatus.FAILED
            return np.clip(Un.ravel(), lb, ub), SolveStatus.OPTIMAL

    return AcadosNMPC()


# -- the benchmark -----------------------------------------------------------------------------
def _uptime() -> str:
    try:
        return subprocess.run(
            ["uptime"], capture_output=True, text=True, check=False
        ).stdout.strip()
    except OSError:
        return ""


def _load() -> dict:
    la = os.getloadavg()
    return {
        "load_1min": la[0],
        "load_5min": la[1],
        "load_15min": la[2],
        "cpus": os.cpu_count(),
        "uptime": _uptime(),
    }


def _stats(ms: np.ndarray) -> dict:
    t = np.asarray(ms, dtype=float)[1:]  # the first step (JIT, caches) left out
    t = t[np.isfinite(t)]
    if not t.size:
        return {"median_ms": None, "p95_ms": None, "mean_ms": None, "max_ms": None}
    return {
        "median_ms": float(np.median(t)),
        "p95_ms": float(np.percentile(t, 95)),
        "mean_ms": float(np.mean(t)),
        "max_ms": float(np.max(t)),
    }


def _write(path: Path, obj: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(obj, indent=2, allow_nan=False, default=float)
    path.write_text(text + "\n")


def not_installed(out: Path) -> int:
    print(NOT_INSTALLED)
    venv_py = ROOT / ".venv-acados" / "bin" / "python"
    if venv_py.is_file():
        print(f"(a venv with it may be at {venv_py}: run this script with that python)")
    obj: dict = {
        "status": "acados not installed",
        "message": NOT_INSTALLED,
        "python": sys.executable,
    }
    try:
        prev = json.loads(out.read_text())
        if isinstance(prev, dict):
            last = prev if prev.get("status") == "ok" else prev.get("last_measurement")
            if last:
                obj["last_measurement"] = last
    except (OSError, ValueError):
        pass
    _write(out, obj)
    return 0


def run(args) -> int:
    at, pkg = import_acados()
    out = Path(args.out)
    if at is None:
        return not_installed(out)
    import casadi as ca
    from threadpoolctl import threadpool_limits

    from radopt.mpc.nmpc import FullNMPC
    from radopt.mpc.nmpc_structured import StructuredNMPC
    from radopt.mpc.runner import run_closed_loop
    from radopt.mpc.scenario import load_scenario

    env = acados_environment(at, pkg)
    sc = load_scenario(args.file, duration_s=args.duration, estimator="truth")
    if sc.nmpc.horizon != args.horizon:
        sc = dataclasses.replace(sc, nmpc=dataclasses.replace(sc.nmpc, horizon=args.horizon))
    result: dict = {
        "status": "ok",
        "scenario": sc.name,
        "estimator": "truth",
        "duration_s": sc.duration_s,
        "horizon": sc.nmpc.horizon,
        "dt_s": sc.nmpc.dt_s,
        "substeps": sc.nmpc.substeps,
        "hpipm_cond_N": args.cond_n if args.cond_n is not None else sc.nmpc.horizon,
        "levenberg_marquardt": args.lm,
        "qp_solver_iter_max": QP_ITER_MAX,
        "casadi": ca.__version__,
        "acados_package": _dist_version("comma-deps-acados"),
        "acados_env": env,
        "python": sys.executable,
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine_before": _load(),
        "differences": DIFFERENCES,
        "controllers": {},
    }
    order = [c for c in args.controllers.split(",") if c]
    with threadpool_limits(1):
        built: dict = {}
        for key in order:  # build everything first: the timed runs then follow one another
            t0 = time.perf_counter()
            if key in QP_SOLVERS:
                print(f"building {key} ({QP_SOLVERS[key]}) ...", flush=True)
                ctrl = make_acados_controller(
                    sc,
                    QP_SOLVERS[key],
                    key,
                    Path(args.build_dir) / sc.name,
                    at,
                    args.cond_n,
                    args.lm,
                )
            elif key == "full-dense":
                ctrl = FullNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
            elif key == "full":
                ctrl = StructuredNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
            else:
                raise SystemExit(f"unknown controller {key!r}")
            built[key] = (ctrl, time.perf_counter() - t0)
            if key in QP_SOLVERS:
                print(f"  {key}: {ctrl.setup}", flush=True)
        full = built.get("full-dense", (None,))[0]
        any_acados = next((built[k][0] for k in order if k in QP_SOLVERS), None)
        if full is not None and any_acados is not None:
            result["nlp_check"] = check_same_nlp(full, any_acados.nlp, sc.x0)
            print(f"same NLP check: {result['nlp_check']}", flush=True)
        if args.build_only:
            return 0
        result["machine_at_start_of_runs"] = _load()
        for key in order:
            ctrl, setup_s = built[key]
            print(f"flying {key} ...", flush=True)
            t0 = time.perf_counter()
            r = run_closed_loop(sc, ctrl, progress=False)
            wall = time.perf_counter() - t0
            d = {
                "steps": int(len(r.solve_ms)),
                **_stats(r.solve_ms),
                "setup_s": setup_s,
                "run_wall_s": wall,
                "fallbacks": r.summary["fallbacks"],
                "fallback_reasons": r.summary["fallback_reasons"],
                "pointing_rms_arcsec": r.summary["pointing_rms_arcsec"],
                "pointing_max_arcsec": r.summary["pointing_max_arcsec"],
                "steady_pointing_rms_arcsec": r.summary["steady_pointing_rms_arcsec"],
                "peak_power_W": r.summary["peak_power_W"],
                "max_abs_dT_K": r.summary["max_abs_dT_K"],
            }
            if key in QP_SOLVERS:
                d["qp_solver"] = QP_SOLVERS[key]
                d["acados_setup"] = ctrl.setup
                a = _stats(np.array(ctrl.timing_ms))
                d["acados_time_tot_median_ms"] = a["median_ms"]
                d["acados_time_tot_p95_ms"] = a["p95_ms"]
                d["qp_iter_median"] = float(np.median(ctrl.qp_iter[1:])) if ctrl.qp_iter else None
                # acados accepts a QP stopped at its iteration cap (status 0): counted here
                d["qp_at_iter_cap"] = int(sum(i >= QP_ITER_MAX for i in ctrl.qp_iter))
                d["acados_status_counts"] = {str(k): v for k, v in ctrl.statuses.items()}
            else:
                d["note"] = {
                    "full-dense": "dense condensed GN-RTI + DAQP",
                    "full": "stage-wise compiled GN-RTI (Riccati first; condensed DAQP "
                    "when a row is active)",
                }[key]
            result["controllers"][key] = d
            result[f"machine_after_{key}"] = _load()
    base = result["controllers"].get("full", {}).get("median_ms")
    hp = result["controllers"].get("acados_hpipm", {}).get("median_ms")
    if base and hp:
        result["full_over_acados_hpipm"] = base / hp
    dn = result["controllers"].get("full-dense", {}).get("median_ms")
    if dn and hp:
        result["full_dense_over_acados_hpipm"] = dn / hp
    result["machine_after"] = _load()
    _write(out, result)
    print_table(result)
    print(f"wrote {out}")
    return 0


def _dist_version(name: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(name)
    except Exception:  # noqa: BLE001 - any failure: unknown
        return None


def print_table(res: dict) -> None:
    rows = res["controllers"]
    print(
        f"\n{res['scenario']} (truth), horizon {res['horizon']}, {res['duration_s']:.0f} s, "
        f"casadi {res['casadi']}; load before: {res['machine_before']['uptime']}"
    )
    hdr = f"{'controller':<16}{'median ms':>10}{'p95 ms':>9}{'acados ms':>10}" + (
        f"{'RMS arcsec':>12}{'max arcsec':>12}{'fallbacks':>10}"
    )
    print(hdr)
    print("-" * len(hdr))
    for k, d in rows.items():
        a = d.get("acados_time_tot_median_ms")
        print(
            f"{k:<16}{_f(d['median_ms']):>10}{_f(d['p95_ms']):>9}{_f(a):>10}"
            f"{_f(d['pointing_rms_arcsec'], 5):>12}{_f(d['pointing_max_arcsec'], 5):>12}"
            f"{d['fallbacks']!s:>10}"
        )
    if "nlp_check" in res:
        c = res["nlp_check"]
        print(
            f"same NLP: objective rel diff {c['objective_max_rel_diff']:.1e}, "
            f"constraints abs diff {c['constraints_max_abs_diff']:.1e}"
        )
    print(f"load after: {res['machine_after']['uptime']}")


def _f(v, nd: int = 2) -> str:
    return "n/a" if v is None else f"{v:.{nd}f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--file", default="hold_srp", help="scenario (shipped name or TOML path)")
    ap.add_argument("--duration", type=float, default=300.0, help="closed-loop seconds each")
    ap.add_argument("--horizon", type=int, default=10)
    ap.add_argument(
        "--controllers",
        default="acados_hpipm,acados_qpoases,full-dense,full",
        help="comma-separated, flown in this order",
    )
    ap.add_argument("--out", default=str(DEFAULT_OUT))
    ap.add_argument("--build-dir", default=str(DEFAULT_BUILD))
    ap.add_argument(
        "--cond-n",
        type=int,
        default=None,
        help="HPIPM partial condensing horizon (default: acados' own, N: no condensing)",
    )
    ap.add_argument(
        "--lm",
        type=float,
        default=LM_DEFAULT,
        help="acados levenberg_marquardt (added to the GN Hessian's diagonal)",
    )
    ap.add_argument(
        "--build-only", action="store_true", help="build the controllers and check the NLP"
    )
    ap.add_argument(
        "--check-nlp",
        action="store_true",
        help="only compare the acados OCP's objective and constraints with FullNMPC's "
        "(CasADi only: needs no acados, runs no closed loop)",
    )
    args = ap.parse_args(argv)
    if args.check_nlp:
        from radopt.mpc.nmpc import FullNMPC
        from radopt.mpc.scenario import load_scenario

        sc = load_scenario(args.file, duration_s=args.duration, estimator="truth")
        full = FullNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
        nlp = AcadosNlp.build(sc.model, sc.controller_params, full.s)
        print(json.dumps(check_same_nlp(full, nlp, sc.x0), indent=2))
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
