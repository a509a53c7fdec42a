"""Direct multiple shooting (or collocation) of a slew / spin-up OCP on the one CasADi model.

All decision variables are scaled to O(1): quaternions as they are, rates by a reference
rate, vane temperatures as (T - T_s)/dT_max, pair currents by the current that holds dT_max in
steady state, the final time by its initial guess. Path limits hold at every node and at every
integrator sub-step (RK4) or collocation point, tightened by the problem's margin, so that the
re-simulated trajectory stays inside them between nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from radopt.allocation.attainable import max_torque_along
from radopt.dynamics.integrators import rk4_step  # re-exported: radopt.ocp.transcription.rk4_step
from radopt.dynamics.quaternion import quat_from_axis_angle, quat_multiply
from radopt.ocp.problem import OcpProblem
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K
from radopt.spacecraft.thermal import spacecraft_thermal, steady_pair_current_A

EPS_U = 1e-4
"""Weight of the control-smoothing term added to the minimum-time objective (scaled units)."""


@dataclass
class Scaling:
    """Affine maps between physical and scaled (O(1)) variables."""

    x_off: np.ndarray
    x_sc: np.ndarray
    u_sc: np.ndarray
    T_ref: float


def axis_authority_Nm(p: OcpProblem, axis_B: np.ndarray) -> float:
    """Largest torque along a body axis within the dT box (LP), N m (ideal: the box)."""
    if p.model.actuator == "ideal":
        a = np.abs(axis_B)
        with np.errstate(divide="ignore"):
            return float(np.min(np.where(a > 0, p.limits.torque_max_Nm / a, np.inf)))
    B = effectiveness_matrix_Nm_per_K(p.spacecraft)
    return max_torque_along(B, np.full(B.shape[1], p.limits.dT_max_K), axis_B)


def time_guess_s(p: OcpProblem) -> float:
    """Initial guess of the final time from a rigid bang-bang estimate plus thermal lag."""
    J = p.params.inertia_kgm2
    if p.maneuver == "slew":
        e = p.rotation_axis_body
        Je = float(e @ J @ e)
        tau = axis_authority_Nm(p, e)
        t = 2.0 * np.sqrt(max(p.rotation_angle_rad, 1e-6) * Je / tau)
    else:
        dw = p.w_target_radps - p.w0_radps
        e = dw / np.linalg.norm(dw)
        tau = axis_authority_Nm(p, e)
        t = float(np.linalg.norm(J @ dw)) / tau
    return 1.3 * t + thermal_lag_s(p)


THERMAL_LAG_TIME_CONSTANTS = 2.62
"""Thermal lag of the time guess in time constants of the slowest pair: a bang-bang manoeuvre
waits for the dT ramps at its start, its reversal and its end. 2.62 tau is 120 s on the default
spacecraft (tau = 45.8 s), the lag the measured numbers in docs/ocp.md were taken with; the
spin-ups converge from 120 s and 137 s but not from 114 s, so the guess matters."""


def pair_time_constant_s(th) -> float:
    """Time constant of a pair's temperature difference, s: C / (K + 2 G_gap + G_wall).

    Per vane C dT_v/dt = ... - K (T_v - T_s) - G_gap (T_v - T_w) - G_wall (T_v - T_s), so the
    difference T_a - T_b relaxes with K + 2 G_gap + G_wall (PairThermal, at the sink
    temperature).
    """
    G = th.ted.conductance_W_per_K + 2.0 * th.gap_W_per_K + th.wall_radiation_W_per_K
    return float(th.heat_capacity_J_per_K / G)


def thermal_lag_s(p: OcpProblem) -> float:
    """Thermal lag added to the rigid-body time guess, s ([grid] thermal_lag_s if given).

    0 for the ideal actuator, else THERMAL_LAG_TIME_CONSTANTS time constants of the slowest pair.
    """
    if p.model.actuator == "ideal":
        return 0.0
    if p.grid.thermal_lag_s is not None:
        return p.grid.thermal_lag_s
    tau = max(pair_time_constant_s(th) for th in spacecraft_thermal(p.spacecraft))
    return THERMAL_LAG_TIME_CONSTANTS * tau


def make_scaling(p: OcpProblem, T_guess: float) -> Scaling:
    """Scaling of states, controls and time for problem p."""
    m = p.model
    x_off = np.zeros(m.nx)
    x_sc = np.ones(m.nx)
    w_ref = max(
        np.linalg.norm(p.w_target_radps),
        np.linalg.norm(p.w0_radps),
        2.0 * p.rotation_angle_rad / T_guess if p.maneuver == "slew" else 0.0,
        1e-4,
    )
    lay = m.layout
    x_sc[lay.w] = w_ref
    if m.actuator == "thermal":
        x_off[lay.T] = p.params.sink_temperature_K
        x_sc[lay.T] = p.limits.dT_max_K
        ths = spacecraft_thermal(p.spacecraft)
        I_hold = max(
            float(steady_pair_current_A(th, p.limits.dT_max_K, p.spacecraft.sink_temperature_K))
            for th in ths
        )
        u_sc = np.full(m.nu, min(max(I_hold, 1e-3), p.limits.current_max_A))
    else:
        u_sc = p.limits.torque_max_Nm.astype(float)
    return Scaling(x_off, x_sc, u_sc, T_guess)


def eigenaxis_guess(p: OcpProblem, T: float, N: int) -> tuple[np.ndarray, np.ndarray]:
    """States (N+1, nx) along a smooth eigenaxis profile and zero controls (N, nu)."""
    m = p.model
    lay = m.layout
    X = np.tile(m.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K), (N + 1, 1))
    tau = np.linspace(0, 1, N + 1)
    s = 3 * tau**2 - 2 * tau**3
    ds = (6 * tau - 6 * tau**2) / T
    if p.maneuver == "slew":
        e, th = p.rotation_axis_body, p.rotation_angle_rad
        for k in range(N + 1):
            X[k, lay.q] = quat_multiply(p.q0, quat_from_axis_angle(e, th * s[k]))
            X[k, lay.w] = e * th * ds[k]
    else:
        w = p.w0_radps[None, :] + np.outer(s, p.w_target_radps - p.w0_radps)
        X[:, lay.w] = w
        for k in range(N + 1):
            if k:
                wm = 0.5 * (w[k] + w[k - 1])
                n = np.linalg.norm(wm)
                if n > 0:
                    dq = quat_from_axis_angle(wm, n * T / N)
                    X[k, lay.q] = quat_multiply(X[k - 1, lay.q], dq)
                else:
                    X[k, lay.q] = X[k - 1, lay.q]
    return X, np.zeros((N, m.nu))


SYMMETRY_BREAK_SHARE = 0.2
"""Amplitude of the off-eigenaxis bump of the symmetry-breaking slew guess, as a share of the
slew angle (rad/rad): 36 deg off the eigenaxis at mid-slew for a 180 deg slew."""


def perpendicular_axes(p: OcpProblem) -> tuple[np.ndarray, np.ndarray]:
    """Two unit axes perpendicular to a slew's eigenaxis e (body frame at q0): the one of the
    smallest inertia in the plane normal to e first (the cheaper way off the eigenaxis)."""
    e = p.rotation_axis_body
    a = np.cross(e, [1.0, 0.0, 0.0] if abs(e[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(e, a)
    E = np.column_stack([a, b])
    J = E.T @ p.params.inertia_kgm2 @ E  # inertia in the plane normal to e (2 x 2)
    _, vec = np.linalg.eigh(0.5 * (J + J.T))
    return E @ vec[:, 0], E @ vec[:, 1]


def symmetry_breaking_guess(
    p: OcpProblem, T: float, N: int, axis: np.ndarray, share: float = SYMMETRY_BREAK_SHARE
) -> tuple[np.ndarray, np.ndarray]:
    """The eigenaxis guess turned off the eigenaxis: q_k = q_eig,k (x) exp(axis d sin(pi t/T)),
    with d = share * slew angle (rad), rates unchanged, zero controls.

    From the exact eigenaxis guess a slew about a principal axis of a symmetric spacecraft
    starts on a stationary point of the NLP (every off-axis gradient is zero by symmetry) and
    IPOPT can end there: 229.7 s for the 3U's 180 deg x-slew where 194 s exists. This guess has
    no such symmetry. Spin-ups (no slew angle) get the eigenaxis guess.
    """
    X, U = eigenaxis_guess(p, T, N)
    if p.maneuver != "slew":
        return X, U
    lay = p.model.layout
    d = share * p.rotation_angle_rad
    tau = np.linspace(0.0, 1.0, N + 1)
    for k in range(N + 1):
        bump = quat_from_axis_angle(axis, d * np.sin(np.pi * tau[k]))
        X[k, lay.q] = quat_multiply(X[k, lay.q], bump)
    return X, U


def off_eigenaxis_rad(p: OcpProblem, X: np.ndarray) -> float:
    """Largest angle between the plan's attitudes (N+1, nx) and the slew's eigenaxis path, rad:
    2 asin of the part of vec(q0* (x) q_k) normal to the eigenaxis (0 on the eigenaxis)."""
    lay = p.model.layout
    e = p.rotation_axis_body
    q0c = p.q0 * np.array([1.0, -1.0, -1.0, -1.0])
    worst = 0.0
    for x in X:
        v = quat_multiply(q0c, lay.quaternion(x))[1:]
        off = np.linalg.norm(v - np.dot(v, e) * e)
        worst = max(worst, 2.0 * float(np.arcsin(min(1.0, off))))
    return worst


@dataclass
class Transcription:
    """The built NLP (CasADi Opti) and handles to its variables."""

    opti: ca.Opti
    Z: ca.MX
    V: ca.MX
    tz: ca.MX | None
    T: ca.MX
    X: ca.MX
    U: ca.MX
    scaling: Scaling
    slacks: dict  # limit group -> relative slack variable (elastic problems only)
    map_inputs: tuple = ()  # the mapped interval function's inputs and outputs (MX), for the
    map_outputs: tuple = ()  # structured derivatives (radopt.ocp.structured)


def path_limits(p: OcpProblem) -> list[float]:
    """The limits path_rows scales by: [dT_max K, P_max W, Kn_high, Kn_low]."""
    lim = p.limits
    return [lim.dT_max_K, lim.power_max_W, lim.knudsen[1], lim.knudsen[0]]


def path_rows(p: OcpProblem, xp, u, pv, limits=None) -> list:
    """Path values at one point, scaled by their limits (empty for the ideal actuator):
    [(T_a - T_b)/dT_max (n), power/P_max (1), Kn/Kn_high (n), Kn/Kn_low (n)].

    limits: path_limits(p) (the default) or symbols of them (the compiled derivatives)."""
    m = p.model
    if m.actuator != "thermal":
        return []
    dT_max, P_max, kn_hi, kn_lo = path_limits(p) if limits is None else limits
    y = m.outputs(xp, u, pv)
    names = m.output_names
    kn = y[names.index("knudsen")]
    return [
        m.layout.dT_K(xp) / dT_max,
        y[names.index("power_W")] / P_max,
        kn / kn_hi,
        kn / kn_lo,
    ]


def interval_outputs(
    p: OcpProblem, xo, xs, us, method: str, ins: list, consts: tuple | None = None
) -> list:
    """Outputs of one interval in scaled variables: [z_end, path rows(, collocation defects)].

    ins = [z, v, T(, zc)] (SX); the scaling xo, xs (nx), us (nu) may be numbers (DM) or SX
    symbols, and so may consts = (1/N, path_limits, model parameters), p's when None: the
    compiled derivatives take the scaling, 1/N and the limits as inputs (radopt.ocp.structured),
    so one library serves every phase, grid length and problem on the same spacecraft and
    sub-steps (the model parameters are compiled in: other parameters build another library).
    """
    m, N, M = p.model, p.grid.intervals, p.grid.substeps
    z, v, T = ins[:3]
    x = xo + xs * z
    u = us * v
    if consts is None:
        h, limits, pv = T / N, None, ca.DM(p.params.to_vector())
    else:
        h, limits, pv = T * consts[0], consts[1], consts[2]
    if method == "multiple_shooting":
        Phi = rk4_step(m.f, m.nx, m.nu, m.np, M)
        x_end, x_sub = Phi(x, u, pv, h)
        pts = [x] + [x_sub[:, j] for j in range(M)]
        rows = sum((path_rows(p, xp, u, pv, limits) for xp in pts), [])
        return [(x_end - xo) / xs, ca.vertcat(*rows) if rows else ca.SX.zeros(0)]
    degree = 3
    tau = np.append(0, ca.collocation_points(degree, "legendre"))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for j in range(degree + 1):
        coeff = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                coeff *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = coeff(1.0)
        dcoeff = np.polyder(coeff)
        for r in range(degree + 1):
            C[j, r] = dcoeff(tau[r])
    zc = ca.reshape(ins[3], m.nx, degree)
    xc = ca.repmat(xo, 1, degree) + ca.repmat(xs, 1, degree) * zc
    defects = []
    x_end = D[0] * x
    for j in range(1, degree + 1):
        xp = C[0, j] * x
        for r in range(degree):
            xp = xp + C[r + 1, j] * xc[:, r]
        defects.append((h * m.f(xc[:, j - 1], u, pv) - xp) / xs)
        x_end = x_end + D[j] * xc[:, j - 1]
    pts = [x] + [xc[:, j] for j in range(degree)]
    rows = sum((path_rows(p, xp, u, pv, limits) for xp in pts), [])
    return [(x_end - xo) / xs, ca.vertcat(*rows) if rows else ca.SX.zeros(0), ca.vertcat(*defects)]


def interval_function(p: OcpProblem, sc: Scaling, method: str) -> tuple[ca.Function, int, int]:
    """SX function of one interval in scaled variables, mapped over all intervals later.

    Inputs (z_k, v_k, T[, collocation states]); outputs the scaled state at the interval end
    (shooting) or the collocation defects, and the path values at every checked point:
    per point [(T_a - T_b)/dT_max (n), power/P_max (1), Kn/Kn_high (n), Kn/Kn_low (n)].
    """
    m = p.model
    ins = [ca.SX.sym("z", m.nx), ca.SX.sym("v", m.nu), ca.SX.sym("T")]
    degree = 0 if method == "multiple_shooting" else 3
    if degree:
        ins.append(ca.SX.sym("zc", m.nx * degree))
    outs = interval_outputs(p, ca.DM(sc.x_off), ca.DM(sc.x_sc), ca.DM(sc.u_sc), method, ins)
    npts = (p.grid.substeps if not degree else degree) + 1
    return ca.Function("interval", ins, outs), npts, degree


def build(
    p: OcpProblem,
    T_guess: float,
    *,
    eigenaxis: bool = False,
    elastic: bool = False,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    t_min_s: float | None = None,
    quiescent: bool = True,
) -> Transcription:
    """Build the NLP. elastic adds one relative slack per limit group (for the diagnosis).

    The final time's lower bound is 0.02 T_guess, lowered to t_min_s (a hard lower bound, see
    radopt.ocp.feasibility) when that is smaller, and always below max_time_s.
    """
    m, N = p.model, p.grid.intervals
    sc = make_scaling(p, T_guess)
    opti = ca.Opti()
    Z = opti.variable(m.nx, N + 1)
    V = opti.variable(m.nu, N)
    xo, xs = ca.DM(sc.x_off), ca.DM(sc.x_sc)
    X = ca.repmat(xo, 1, N + 1) + ca.repmat(xs, 1, N + 1) * Z
    U = ca.repmat(ca.DM(sc.u_sc), 1, N) * V
    Xg, Ug = guess if guess is not None else eigenaxis_guess(p, T_guess, N)
    Zg = ((Xg - sc.x_off) / sc.x_sc).T
    opti.set_initial(Z, Zg)
    opti.set_initial(V, (Ug / sc.u_sc).T)
    if p.objective == "min_time":
        tz = opti.variable()
        T = sc.T_ref * tz
        tz_lo = min(0.02, 0.5 * p.max_time_s / sc.T_ref)
        if t_min_s is not None:  # a tiny manoeuvre: 0.02 T_guess would be an artificial bound
            tz_lo = min(tz_lo, max(t_min_s / sc.T_ref, 1e-6))
        if elastic:  # the upper bound is elastic (below), so that its slack can bind
            opti.subject_to(tz >= tz_lo)
        else:
            opti.subject_to(opti.bounded(tz_lo, tz, p.max_time_s / sc.T_ref))
        opti.set_initial(tz, 1.0)
    else:
        tz = None
        T = ca.MX(p.final_time_s)
    lim = p.limits
    mg = 1.0 - lim.margin
    slacks: dict = {}

    def slack(name):
        if not elastic:
            return 0
        if name not in slacks:
            s = opti.variable()
            opti.subject_to(s >= 0)
            opti.set_initial(s, 0.1)
            slacks[name] = s
        return slacks[name]

    x0 = m.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K)
    opti.subject_to(Z[:, 0] == (x0 - sc.x_off) / sc.x_sc)
    thermal = m.actuator == "thermal"
    # control box: TED current or body torque
    ub = (lim.current_max_A * mg / sc.u_sc) if thermal else (lim.torque_max_Nm * mg / sc.u_sc)
    ub = ca.vec(ca.repmat(ca.DM(ub), 1, N))
    s_u = slack("current" if thermal else "torque")
    opti.subject_to(opti.bounded(-ub * (1 + s_u), ca.vec(V), ub * (1 + s_u)))
    # dynamics and path limits, one mapped interval function
    fun, npts, degree = interval_function(p, sc, p.grid.method)
    fmap = fun.map(N, "thread", p.grid.workers) if p.grid.workers > 1 else fun.map(N)
    Trow = ca.repmat(T, 1, N)
    if degree:
        Zc = opti.variable(m.nx * degree, N)
        # each collocation point starts at its interval's initial state: zc_k = [z_k; ...; z_k]
        # (np.repeat along the rows interleaved the components: [q0 q0 q0 q1 ...])
        opti.set_initial(Zc, np.tile(Zg[:, :N], (degree, 1)))
        map_in = (Z[:, :N], V, Trow, Zc)
        z_end, P, defects = map_out = fmap(*map_in)
        opti.subject_to(ca.vec(defects) == 0)
    else:
        map_in = (Z[:, :N], V, Trow)
        z_end, P = map_out = fmap(*map_in)
    opti.subject_to(ca.vec(Z[:, 1:] - z_end) == 0)
    powers = None
    if thermal:
        n = m.n_pairs
        per = 3 * n + 1
        dz = ca.vertcat(*[P[j * per : j * per + n, :] for j in range(npts)])
        powers = ca.vertcat(*[P[j * per + n, :] for j in range(npts)])
        kn_hi = ca.vertcat(*[P[j * per + n + 1 : j * per + 2 * n + 1, :] for j in range(npts)])
        kn_lo = ca.vertcat(*[P[j * per + 2 * n + 1 : (j + 1) * per, :] for j in range(npts)])
        s_dt = slack("dT")
        opti.subject_to(opti.bounded(-mg * (1 + s_dt), ca.vec(dz), mg * (1 + s_dt)))
        opti.subject_to(ca.vec(powers) <= mg * (1 + slack("power")))
        s_kn = slack("knudsen")
        opti.subject_to(ca.vec(kn_hi) <= mg * (1 + s_kn))
        opti.subject_to(ca.vec(kn_lo) >= (2 - mg) * (1 - s_kn))
    # terminal conditions
    for row in terminal_rows(p, X[:, N], sc, quiescent):
        opti.subject_to(row)
    if eigenaxis and p.maneuver == "slew":
        for k in range(1, N):
            for row in eigenaxis_rows(p, X[:, k]):
                opti.subject_to(row == 0)
    # objective
    reg = EPS_U * ca.sumsqr(V) / N
    if elastic:
        J = sum(slacks.values()) + reg
        if tz is not None:
            s_t = slack("time")
            opti.subject_to(tz <= p.max_time_s / sc.T_ref * (1 + s_t))
            J = J + s_t + 1e-3 * tz
    elif p.objective == "min_time":
        J = tz + reg
    elif p.objective == "min_energy":
        # electrical energy / (P_max T): mean of the power at the interval starts
        J = (ca.sum2(powers[0, :]) / N if thermal else ca.sumsqr(V) / N) + reg
    else:  # min_peak_power
        s_pk = opti.variable()
        if thermal:
            opti.subject_to(ca.vec(powers) <= s_pk)
        opti.set_initial(s_pk, 0.5)
        J = s_pk + reg
    opti.minimize(J)
    return Transcription(opti, Z, V, tz, T, X, U, sc, slacks, map_in, tuple(map_out))


def terminal_rows(p: OcpProblem, xN, sc: Scaling, quiescent: bool = True) -> list:
    """The terminal conditions on the final state xN (physical units), as Opti constraints:
    the slew's target attitude the short way, the target rate (scaled by the rate's scale)
    and, for the thermal actuator, every pair quiescent (with quiescent False: only the net
    torque zero at the last instant).
    """
    m, lim = p.model, p.limits
    sc_w = sc.x_sc[m.layout.w][0]
    rows = []
    if p.maneuver == "slew":
        qt = p.q_target
        qc = ca.DM([qt[0], -qt[1], -qt[2], -qt[3]])
        qe = quat_multiply(qc, m.layout.quaternion(xN))
        rows.append(qe[1:4] == 0)
        rows.append(qe[0] >= 0.5)  # the short way: no unwinding
    rows.append((m.layout.rate_radps(xN) - ca.DM(p.w_target_radps)) / sc_w == 0)
    if m.actuator == "thermal":
        # the actuator ends quiescent: every pair's dT = 0 (not only the net torque, which a
        # null-space mix of dT != 0 gives at one instant and loses as the pairs relax). The two
        # vanes of a pair are identical, so with the currents off T_a = T_b stays T_a = T_b
        # (the swap a <-> b is a symmetry at I = 0): no torque ever after (docs/ocp.md).
        if quiescent:
            rows.append(m.layout.dT_K(xN) / lim.dT_max_K == 0)
        else:  # only the net torque at the final instant (the warm-up phase, see solve_ocp)
            pv = ca.DM(p.params.to_vector())
            y = m.outputs(xN, ca.DM.zeros(m.nu), pv)
            tau_scale = axis_authority_Nm(p, np.array([0.0, 0.0, 1.0]))
            rows.append(y[m.output_names.index("torque_Nm")] / tau_scale == 0)
    return rows


def eigenaxis_rows(p: OcpProblem, xk) -> list:
    """The two components of vec(q0* (x) q_k) normal to the slew's eigenaxis (zero on it)."""
    e = p.rotation_axis_body
    e1 = np.cross(e, [1.0, 0, 0] if abs(e[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e, e1)
    q0c = ca.DM([p.q0[0], -p.q0[1], -p.q0[2], -p.q0[3]])
    qr = quat_multiply(q0c, p.model.layout.quaternion(xk))
    return [ca.dot(ca.DM(e1), qr[1:4]), ca.dot(ca.DM(e2), qr[1:4])]
