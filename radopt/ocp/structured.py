"""Compiled, structure-exploiting derivatives of the OCP's NLP (the default route of solve_ocp).

CasADi's own Hessian of the Lagrangian (MX, forward over reverse through the mapped interval
function) took ~0.56 s an evaluation on slew_90deg (N = 30, nx = 55) and its constraint
Jacobian ~0.14 s; code generation of the whole NLP gives a 260 MB C file, and of one interval's
SX Hessian 1.25e6 instructions (32 MB of C). Here instead:

- per interval, the Jacobian J_k and the Hessian H_k = d2(mu_k^T F)/dw_k^2 of the interval
  function F (mu_k: the multipliers of its outputs) are computed by small functions compiled
  to C (radopt.compiled) and placed into the NLP's sparse Jacobian and upper-triangular Hessian
  by one constant sparse matrix each; the rest of the NLP (terminal and eigenaxis constraints,
  objective) is differentiated by CasADi, without the interval function in its graph;
- the thermal actuator's interval (RK4) is split exactly: the vanes' temperatures do not depend
  on the attitude or the rate and each pair's depend on that pair's current only, and the rigid
  body sees them only through the torque at each RK4 stage (3 numbers, 4 per sub-step), so
  H_k = J_a^T H_R J_a + H_th with a = (attitude, rate, T, stage torques): H_R the Hessian of the
  rigid-body step in a (44 x 44), J_a the stage torques' Jacobian, H_th the pair-separable
  Hessian of the thermal outputs plus nu^T (stage torques), nu the rigid step's adjoint;
- the scaling, 1/N and the path limits are inputs of the compiled functions, so every phase
  and start of a solve, and every problem on the same spacecraft (model parameters) with the
  same sub-steps, loads one cached library (~50 s to build for slew_90deg's, once).

The NLP and its optimum are the uncompiled route's; only how its derivatives are evaluated
differs (tests/test_ocp_compiled.py compares both against CasADi's at random points).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sps

from radopt.compiled import compile_functions
from radopt.dynamics.params import unpack
from radopt.ocp.problem import OcpProblem
from radopt.ocp.transcription import Scaling, interval_outputs, path_limits, path_rows

SPLIT_CHECK_RTOL = 1e-10
"""The split thermal interval must reproduce the model's RK4 step to this relative error
(checked at a random point when the derivatives are built); else the direct route is used."""
DIRECT_MAX_INSTRUCTIONS = 400_000
"""Largest per-interval Hessian compiled as it is (direct route); bigger ones stay interpreted."""


@dataclass(frozen=True)
class IntervalDerivatives:
    """Per-interval derivative functions of the transcription's interval function.

    jac (w..., s) -> J (n_out x n_w); hess (w..., s, mu) -> H (n_w x n_w, symmetric), with
    w... the interval function's inputs (z, v, T[, collocation states]), s the constants
    (constants_vector: scaling, 1/N, path limits) and mu the multipliers of its outputs
    stacked. compiled says whether they run as C; note says why not; compile_time_s is this
    build's code generation and compiler time, s (small when the library came from the cache).
    """

    jac: ca.Function
    hess: ca.Function
    route: str  # "thermal split" or "direct"
    compiled: bool
    cached: bool
    compile_time_s: float
    note: str = ""


def constants_vector(p: OcpProblem, sc) -> np.ndarray:
    """The constants input s of the derivative functions: (x_off, x_sc, u_sc, 1/N,
    path_limits (4)). The model parameters stay numbers in the code: folded in, the compiled
    Hessian is a third smaller and faster than with them as inputs."""

    return np.concatenate([sc.x_off, sc.x_sc, sc.u_sc, [1.0 / p.grid.intervals], path_limits(p)])


def _n_constants(p: OcpProblem) -> int:
    m = p.model
    return 2 * m.nx + m.nu + 5


def _symbols(p: OcpProblem, degree: int):
    m = p.model
    ins = [ca.SX.sym("z", m.nx), ca.SX.sym("v", m.nu), ca.SX.sym("T")]
    if degree:
        ins.append(ca.SX.sym("zc", m.nx * degree))
    return ins, ca.SX.sym("s", _n_constants(p))


def _split_constants(p: OcpProblem, s):
    """(x_off, x_sc, u_sc, (1/N, path limits, model parameters)) from s (the parameters: p's)."""
    nx, nu = p.model.nx, p.model.nu
    k = 2 * nx + nu
    limits = [s[k + 1 + i] for i in range(4)]
    pv = ca.DM(p.params.to_vector())
    return s[:nx], s[nx : 2 * nx], s[2 * nx : k], (s[k], limits, pv)


def _direct(p: OcpProblem, compile_it: bool) -> IntervalDerivatives:
    """J and H of the whole interval function by SX (ideal actuator, collocation)."""

    degree = 3 if p.grid.method == "collocation" else 0
    ins, s = _symbols(p, degree)
    xo, xs, us, consts = _split_constants(p, s)
    outs = interval_outputs(p, xo, xs, us, p.grid.method, ins, consts)
    y = ca.vertcat(*[ca.vec(o) for o in outs])
    w = ca.vertcat(*ins)
    mu = ca.SX.sym("mu", y.numel())
    jac = ca.Function("radopt_ocp_jac", [*ins, s], [ca.jacobian(y, w)])
    hess = ca.Function("radopt_ocp_hess", [*ins, s, mu], [ca.hessian(ca.dot(mu, y), w)[0]])
    if not compile_it:
        return IntervalDerivatives(jac, hess, "direct", False, False, 0.0, "uncompiled")
    if hess.n_instructions() > DIRECT_MAX_INSTRUCTIONS:
        note = f"interval Hessian too large to compile ({hess.n_instructions()} instructions)"
        return IntervalDerivatives(jac, hess, "direct", False, False, 0.0, note)
    c = compile_functions([jac, hess], "radopt_ocp_direct", "ocp")
    if c.functions is None:
        return IntervalDerivatives(jac, hess, "direct", False, False, c.compile_time_s, c.note)
    return IntervalDerivatives(*c.functions, "direct", True, c.cached, c.compile_time_s)


def _split_slices(p: OcpProblem) -> tuple[slice, slice]:
    """(attitude and rate, vane temperatures) of the state (the layout's); the split needs
    them to be its two contiguous parts, in that order."""
    lay = p.model.layout
    rb, th = lay.attitude_rate, lay.T
    if rb.start != 0 or th.start != rb.stop or th.stop != p.model.nx:
        raise ValueError("the state is not (attitude and rate, vane temperatures)")
    return rb, th


def _thermal_split(p: OcpProblem):
    """SX pieces of the split thermal RK4 interval (see the module docstring).

    th: (z_th, v, T, s) -> (z_th at the end, path rows, stage torques (3, 4M) as a column);
    rb: (z_rb, T, stage torques, s) -> z_rb at the end. z_rb = scaled attitude and rate (7).
    """

    m, M = p.model, p.grid.substeps
    rbs, ths = _split_slices(p)
    nx, nu, nr = m.nx, m.nu, rbs.stop
    zr, zt, v, T = ca.SX.sym("zr", nr), ca.SX.sym("zt", nx - nr), ca.SX.sym("v", nu), ca.SX.sym("T")
    s = ca.SX.sym("s", _n_constants(p))
    xo, xs, us, (inv_N, limits, pv) = _split_constants(p, s)
    u = us * v
    dt = T * inv_N / M
    rest = ca.DM.zeros(nr)  # any attitude and rate (unit quaternion, at rest): not seen below
    rest[m.layout.q.start] = 1.0
    P = unpack(pv)
    idx = m.output_names.index("torque_Nm")

    def full(xr, xt):
        return ca.vertcat(xr, xt)

    def f_th(xt):
        return m.f(full(rest, xt), u, pv)[ths]

    def torque(xt):
        return m.outputs(full(rest, xt), u, pv)[idx]

    # the rigid body's rate of change with the actuator torque given (it enters linearly,
    # J^-1 tau): at equal vane temperatures (no actuator torque) plus J^-1 (tau - tau_quiet)
    xt_quiet = ca.repmat(P["sink_temperature_K"], nx - nr, 1)
    J = ca.reshape(P["inertia_kgm2"], 3, 3).T  # row-major in the vector, as in the model
    Jinv = ca.DM(np.linalg.inv(np.asarray(ca.DM(J).full())))
    zero_u = ca.DM.zeros(nu)
    tau_quiet = m.outputs(full(rest, xt_quiet), zero_u, pv)[idx]

    def f_rb(xr, tau):
        base = m.f(full(xr, xt_quiet), zero_u, pv)[rbs]
        return base + ca.vertcat(ca.DM.zeros(4), ca.mtimes(Jinv, tau - tau_quiet))

    xt = xo[ths] + xs[ths] * zt
    pts = [xt]
    taus = []
    for _ in range(M):
        k1 = f_th(xt)
        a2 = xt + dt / 2 * k1
        k2 = f_th(a2)
        a3 = xt + dt / 2 * k2
        k3 = f_th(a3)
        a4 = xt + dt * k3
        k4 = f_th(a4)
        taus += [torque(xt), torque(a2), torque(a3), torque(a4)]
        xt = xt + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        pts.append(xt)
    rows = sum((path_rows(p, full(rest, xp), u, pv, limits) for xp in pts), [])
    zt_end = (xt - xo[ths]) / xs[ths]
    tau_col = ca.vertcat(*taus)
    th = ca.Function("th", [zt, v, T, s], [zt_end, ca.vertcat(*rows), tau_col])
    tau_s = ca.SX.sym("tau", 3 * 4 * M)
    xr = xo[rbs] + xs[rbs] * zr
    for j in range(M):
        t1, t2, t3, t4 = (tau_s[3 * (4 * j + i) : 3 * (4 * j + i + 1)] for i in range(4))
        k1 = f_rb(xr, t1)
        k2 = f_rb(xr + dt / 2 * k1, t2)
        k3 = f_rb(xr + dt / 2 * k2, t3)
        k4 = f_rb(xr + dt * k3, t4)
        xr = xr + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    zr_end = (xr - xo[rbs]) / xs[rbs]
    rb = ca.Function("rb", [zr, T, tau_s, s], [zr_end])
    return th, rb


def _split_pieces(p: OcpProblem):
    """The four compiled pieces of the thermal split: th_jac, th_hess, rb_jac, rb_hess."""
    th, rb = _thermal_split(p)
    zt, v, T, s = (th.sx_in(i) for i in range(4))
    zt_end, rows, tau = th(zt, v, T, s)
    wt = ca.vertcat(zt, v, T)
    y_th = ca.vertcat(zt_end, rows)
    th_jac = ca.Function(
        "radopt_ocp_th_jac", [zt, v, T, s], [tau, ca.jacobian(tau, wt), ca.jacobian(y_th, wt)]
    )
    mu_th = ca.SX.sym("mu_th", y_th.numel())
    nu = ca.SX.sym("nu", tau.numel())
    L_th = ca.dot(mu_th, y_th) + ca.dot(nu, tau)
    th_hess = ca.Function("radopt_ocp_th_hess", [zt, v, T, s, mu_th, nu], [ca.hessian(L_th, wt)[0]])
    zr, Tr, ts, sr = (rb.sx_in(i) for i in range(4))
    zr_end = rb(zr, Tr, ts, sr)
    a = ca.vertcat(zr, Tr, ts)
    rb_jac = ca.Function("radopt_ocp_rb_jac", [zr, Tr, ts, sr], [ca.jacobian(zr_end, a)])
    mu_r = ca.SX.sym("mu_r", zr_end.numel())
    L_r = ca.dot(mu_r, zr_end)
    H_r, g_r = ca.hessian(L_r, a)
    rb_hess = ca.Function(
        "radopt_ocp_rb_hess", [zr, Tr, ts, sr, mu_r], [g_r[zr.numel() + 1 :], H_r]
    )
    return th, rb, [th_jac, th_hess, rb_jac, rb_hess]


def _check_split(p: OcpProblem, th, rb) -> str:
    """'' when the split interval reproduces the model's interval function at a random point."""

    ins, s = _symbols(p, 0)
    xo, xs, us, consts = _split_constants(p, s)
    ref = ca.Function("ref", [*ins, s], interval_outputs(p, xo, xs, us, p.grid.method, ins, consts))
    rng = np.random.default_rng(1)
    m = p.model
    z = rng.uniform(-0.5, 0.5, m.nx)
    lay = m.layout
    rbs, ths = _split_slices(p)
    z[lay.q] = [0.8, 0.3, -0.4, 0.3]
    v, T = rng.uniform(-0.5, 0.5, m.nu), 100.0
    x_sc = np.ones(m.nx)
    x_sc[lay.w], x_sc[lay.T] = 1e-3, 2.0
    x_off = np.zeros(m.nx)
    x_off[lay.T] = p.params.sink_temperature_K
    sv = constants_vector(p, Scaling(x_off, x_sc, np.full(m.nu, 0.5), 100.0))
    z_end, P = (np.asarray(o.full()).ravel() for o in ref(z, v, T, sv))
    zt_end, rows, tau = th(z[ths], v, T, sv)
    zr_end = rb(z[rbs], T, tau, sv)
    mine = np.r_[np.asarray(zr_end.full()).ravel(), np.asarray(zt_end.full()).ravel()]
    err = max(
        np.abs(mine - z_end).max() / max(1.0, np.abs(z_end).max()),
        np.abs(np.asarray(rows.full()).ravel() - P).max() / max(1.0, np.abs(P).max()),
    )
    return "" if err < SPLIT_CHECK_RTOL else f"thermal split check failed ({err:.2e})"


def _split_assembly(p: OcpProblem, pieces) -> tuple[ca.Function, ca.Function]:
    """The interval's jac and hess (MX) from the split pieces (compiled or not)."""
    th_jac, th_hess, rb_jac, rb_hess = pieces
    m = p.model
    rbs, ths = _split_slices(p)
    nx, nu, nr = m.nx, m.nu, rbs.stop
    z, v, T = ca.MX.sym("z", nx), ca.MX.sym("v", nu), ca.MX.sym("T")
    s = ca.MX.sym("s", _n_constants(p))
    zr, zt = z[rbs], z[ths]
    tau, J_tau, J_th = th_jac(zt, v, T, s)
    ntau, nwt = tau.numel(), nx - nr + nu + 1
    nw = nx + nu + 1
    # a = (z_rb, T, stage torques) as a function of w = (z, v, T)
    J_a = ca.vertcat(
        ca.horzcat(ca.MX.eye(nr), ca.MX(nr, nwt)),
        ca.horzcat(ca.MX(1, nw - 1), ca.MX.ones(1, 1)),
        ca.horzcat(ca.MX(ntau, nr), J_tau),
    )
    J_r = rb_jac(zr, T, tau, s)
    jac = ca.vertcat(ca.mtimes(J_r, J_a), ca.horzcat(ca.MX(J_th.size1(), nr), J_th))
    n_out = jac.size1()
    mu = ca.MX.sym("mu", n_out)
    nu_tau, H_r = rb_hess(zr, T, tau, s, mu[rbs])  # mu's first nx rows: z_end's, in state order
    H_th = th_hess(zt, v, T, s, mu[nr:], nu_tau)
    H = ca.mtimes(J_a.T, ca.mtimes(H_r, J_a)) + ca.diagcat(ca.MX(nr, nr), H_th)
    return (
        ca.Function("radopt_ocp_jac", [z, v, T, s], [jac]),
        ca.Function("radopt_ocp_hess", [z, v, T, s, mu], [H]),
    )


def interval_derivatives(p: OcpProblem, compiled: bool = True) -> IntervalDerivatives:
    """The per-interval derivative functions of p's transcription, compiled when asked and a C
    compiler is found (otherwise interpreted, with the reason in note)."""
    if p.model.actuator != "thermal" or p.grid.method != "multiple_shooting":
        return _direct(p, compiled)
    try:
        th, rb, pieces = _split_pieces(p)
        why = _check_split(p, th, rb)
    except ValueError as exc:  # a state layout the split does not cover
        th = rb = pieces = None
        why = f"thermal split not applicable ({exc})"
    if why:
        d = _direct(p, compiled)
        return IntervalDerivatives(
            d.jac, d.hess, d.route, d.compiled, d.cached, d.compile_time_s, why
        )
    if not compiled:
        jac, hess = _split_assembly(p, pieces)
        return IntervalDerivatives(jac, hess, "thermal split", False, False, 0.0, "uncompiled")
    c = compile_functions(pieces, "radopt_ocp_split", "ocp")
    jac, hess = _split_assembly(p, c.functions if c.functions is not None else pieces)
    return IntervalDerivatives(
        jac, hess, "thermal split", c.functions is not None, c.cached, c.compile_time_s, c.note
    )


def _constant(expr, args) -> sps.csc_matrix:
    """The value of an MX expression that must not depend on args, as a scipy CSC matrix."""
    if ca.depends_on(expr, ca.vertcat(*[ca.vec(a) for a in args])):
        raise ValueError("not constant")
    val = ca.Function("c", [], [expr])()["o0"]
    sp = val.sparsity()
    return sps.csc_matrix(
        (np.asarray(val.nonzeros()), np.asarray(sp.row()), np.asarray(sp.colind())),
        shape=(sp.size1(), sp.size2()),
    )


def _indices(sp: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every nonzero of sp, in CasADi's (column-major) order."""
    return np.asarray(sp.row(), dtype=np.int64), np.asarray(sp.get_col(), dtype=np.int64)


def _assemble(shape, parts, n_src: int, triu: bool):
    """Sparsity of the sum of parts and the sparse matrix taking their nonzeros to its nonzeros.

    parts: (rows, cols, coefficients, source indices) of each contribution; n_src the length
    of the source vector (the sources' nonzeros stacked).
    """
    nr, nc = shape
    rows = np.concatenate([r for r, _, _, _ in parts])
    cols = np.concatenate([c for _, c, _, _ in parts])
    coef = np.concatenate([a for _, _, a, _ in parts])
    src = np.concatenate([i for _, _, _, i in parts])
    if triu:
        lo = rows > cols
        rows, cols = np.where(lo, cols, rows), np.where(lo, rows, cols)
    keys = cols.astype(np.int64) * nr + rows
    uniq, where = np.unique(keys, return_inverse=True)
    S = sps.csc_matrix((coef, (where, src)), shape=(uniq.size, n_src))
    r_u, c_u = uniq % nr, uniq // nr
    colind = np.searchsorted(c_u, np.arange(nc + 1))
    sp = ca.Sparsity(nr, nc, colind.tolist(), r_u.tolist())
    return sp, ca.DM(
        ca.Sparsity(S.shape[0], S.shape[1], S.indptr.tolist(), S.indices.tolist()), S.data
    )


def nlp_derivative_functions(p: OcpProblem, tr, d: IntervalDerivatives) -> dict:
    """nlpsol options {"jac_g", "hess_lag"} of tr (a Transcription built with map handles)."""
    opti = tr.opti
    x, g, f, lam_g, par = opti.x, opti.g, opti.f, opti.lam_g, opti.p
    ins, outs = tr.map_inputs, tr.map_outputs
    N = outs[0].size2()
    ysym = [ca.MX.sym(f"y{i}", o.sparsity()) for i, o in enumerate(outs)]
    gy, fy = ca.graph_substitute([g, f], list(outs), ysym)
    Y = ca.vertcat(*[ca.vec(y) for y in ysym])
    W = ca.vertcat(*[ca.vec(w) for w in ins])
    C = _constant(ca.jacobian(gy, Y), [x, Y])  # how the constraints use the interval outputs
    cf = _constant(ca.jacobian(fy, Y), [x, Y])
    A = _constant(ca.jacobian(W, x), [x]).tocsr()  # each interval input is one scaled variable
    if np.any(np.diff(A.indptr) > 1):
        raise ValueError("an interval input mixes decision variables")
    w_x = np.full(A.shape[0], -1)
    w_a = np.zeros(A.shape[0])
    has = np.diff(A.indptr) == 1
    w_x[has] = A.indices
    w_a[has] = A.data
    n_in = [int(w.size1()) for w in ins]
    n_out = [int(o.size1()) for o in outs]
    off_in = np.r_[0, np.cumsum([n * N for n in n_in])]
    off_out = np.r_[0, np.cumsum([n * N for n in n_out])]
    loc_in = np.concatenate([off_in[i] + np.arange(n) for i, n in enumerate(n_in)])
    loc_out = np.concatenate([off_out[i] + np.arange(n) for i, n in enumerate(n_out)])
    step_in = np.concatenate([np.full(n, n) for n in n_in])
    step_out = np.concatenate([np.full(n, n) for n in n_out])
    scal = ca.DM(constants_vector(p, tr.scaling))
    S = ca.repmat(scal, 1, N)
    jmap, hmap = d.jac.map(N), d.hess.map(N)
    # interval Jacobians into the constraint Jacobian: J_g = dg/dx|_Y + C blockdiag(J_k) A
    Jb = jmap(*ins, S)
    nb = d.jac.sparsity_out(0).nnz()
    k = np.repeat(np.arange(N), nb)
    br, bc = (np.tile(a, N) for a in _indices(d.jac.sparsity_out(0)))
    y_idx = loc_out[br] + k * step_out[br]
    w_idx = loc_in[bc] + k * step_in[bc]
    keep = w_x[w_idx] >= 0
    e = np.flatnonzero(keep)
    Py = sps.csc_matrix((w_a[w_idx[e]], (y_idx[e], e)), shape=(C.shape[1], k.size))
    Q = (C @ Py).tocoo()
    Jx = ca.jacobian(gy, x)
    if ca.depends_on(Jx, Y):
        raise ValueError("the constraints are not linear in the interval outputs")
    jxr, jxc = _indices(Jx.sparsity())
    ng, nxv = g.size1(), x.size1()
    sp_J, S_J = _assemble(
        (ng, nxv),
        [
            (jxr, jxc, np.ones(jxr.size), np.arange(jxr.size)),
            (Q.row, w_x[w_idx[Q.col]], Q.data, jxr.size + Q.col),
        ],
        jxr.size + k.size,
        triu=False,
    )
    src_J = ca.vertcat(_flat(Jx), _flat(Jb))
    jac_nz = ca.mtimes(S_J, src_J)
    J_g = ca.sparsity_cast(jac_nz, sp_J)
    jac_g = ca.Function("nlp_jac_g", [x, par], [g, J_g], ["x", "p"], ["g", "jac_g_x"])
    # Hessian: d2/dx2 of (lam_f f + lam_g' g)|_Y + sum_k A_k' H_k(mu_k) A_k, mu = dL/dY
    lam_f = ca.MX.sym("lam_f")
    mu = ca.mtimes(_dm(C.T.tocsc()), lam_g) + lam_f * _dm(cf.T.tocsc())
    Mu = ca.vertcat(
        *[ca.reshape(mu[off_out[i] : off_out[i + 1]], n, N) for i, n in enumerate(n_out)]
    )
    Hb = hmap(*ins, S, Mu)
    L = lam_f * fy + ca.dot(lam_g, gy)
    Hx = ca.triu(ca.hessian(L, x)[0])
    if ca.depends_on(Hx, Y):
        raise ValueError("the Lagrangian is not linear in the interval outputs")
    hxr, hxc = _indices(Hx.sparsity())
    nh = d.hess.sparsity_out(0).nnz()
    k = np.repeat(np.arange(N), nh)
    hr, hc = (np.tile(a, N) for a in _indices(d.hess.sparsity_out(0)))
    w1, w2 = loc_in[hr] + k * step_in[hr], loc_in[hc] + k * step_in[hc]
    x1, x2 = w_x[w1], w_x[w2]
    e = np.flatnonzero((x1 >= 0) & (x2 >= 0) & (x1 <= x2))
    sp_H, S_H = _assemble(
        (nxv, nxv),
        [
            (hxr, hxc, np.ones(hxr.size), np.arange(hxr.size)),
            (x1[e], x2[e], w_a[w1[e]] * w_a[w2[e]], hxr.size + e),
        ],
        hxr.size + k.size,
        triu=True,
    )
    src_H = ca.vertcat(_flat(Hx), _flat(Hb))
    H = ca.sparsity_cast(ca.mtimes(S_H, src_H), sp_H)
    hess = ca.Function(
        "nlp_hess_l", [x, par, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]
    )
    return {"jac_g": jac_g, "hess_lag": hess}


def _dm(M: sps.csc_matrix) -> ca.DM:
    return ca.DM(ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist()), M.data)


def _flat(B: ca.MX) -> ca.MX:
    """The nonzeros of B as a column, in CasADi's order."""
    return ca.sparsity_cast(B, ca.Sparsity.dense(B.nnz(), 1))


__all__ = ["IntervalDerivatives", "interval_derivatives", "nlp_derivative_functions"]
