"""The OCP's NLP ordered stage by stage, for Fatrop (CasADi's structure-exploiting interior point).

The same transcription as radopt.ocp.transcription.build (the same scaled variables, interval
function, path limits, terminal conditions, objective and initial guess), with the variables
declared and the constraints added one stage at a time: stage k holds its state z_k (and the
scaled final time, carried as a state with tz_{k+1} = tz_k, since Fatrop has no global
variables), its control v_k (and collocation states); then the gap z_{k+1} = F(z_k, v_k, T) and the
stage's path constraints. CasADi's Fatrop interface detects that structure from the order
(``structure_detection = "auto"``): a constraint belongs to the stage at which it is added.

The elastic diagnosis (one global slack per limit group) is not stage-wise; it stays IPOPT's.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from radopt.ocp.problem import OcpProblem
from radopt.ocp.transcription import (
    EPS_U,
    Transcription,
    eigenaxis_guess,
    eigenaxis_rows,
    interval_function,
    make_scaling,
    terminal_rows,
)


def build_stagewise(
    p: OcpProblem,
    T_guess: float,
    *,
    eigenaxis: bool = False,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    t_min_s: float | None = None,
    quiescent: bool = True,
) -> Transcription:
    """Build the NLP of `build` (not elastic) in stage order; the same Transcription handles."""
    m, N = p.model, p.grid.intervals
    sc = make_scaling(p, T_guess)
    opti = ca.Opti()
    fun, npts, degree = interval_function(p, sc, p.grid.method)
    Xg, Ug = guess if guess is not None else eigenaxis_guess(p, T_guess, N)
    Zg = ((Xg - sc.x_off) / sc.x_sc).T
    Vg = (Ug / sc.u_sc).T
    Zcg = np.tile(Zg[:, :N], (degree, 1)) if degree else None  # zc is [c_1; ...; c_d]
    min_time = p.objective == "min_time"
    peak = p.objective == "min_peak_power"
    thermal = m.actuator == "thermal"
    lim = p.limits
    mg = 1.0 - lim.margin
    ub = (lim.current_max_A * mg / sc.u_sc) if thermal else (lim.torque_max_Nm * mg / sc.u_sc)
    ub = ca.DM(ub)

    zs, vs, tzs, pks, zcs = [], [], [], [], []
    for k in range(N + 1):  # variables, stage by stage: states, then controls
        zs.append(opti.variable(m.nx))
        opti.set_initial(zs[k], Zg[:, k])
        if min_time:
            tzs.append(opti.variable())
            opti.set_initial(tzs[k], 1.0)
        if peak:
            pks.append(opti.variable())
            opti.set_initial(pks[k], 0.5)
        if k < N:
            vs.append(opti.variable(m.nu))
            opti.set_initial(vs[k], Vg[:, k])
            if degree:
                zcs.append(opti.variable(m.nx * degree))
                opti.set_initial(zcs[k], Zcg[:, k])

    if min_time:
        T_of = [sc.T_ref * tz for tz in tzs]
        tz_lo = min(0.02, 0.5 * p.max_time_s / sc.T_ref)
        if t_min_s is not None:
            tz_lo = min(tz_lo, max(t_min_s / sc.T_ref, 1e-6))
    else:
        T_of = [ca.MX(p.final_time_s)] * (N + 1)

    x0 = m.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K)
    xo, xs = ca.DM(sc.x_off), ca.DM(sc.x_sc)
    opti.subject_to(zs[0] == (x0 - sc.x_off) / sc.x_sc)
    power_rows = []
    for k in range(N):  # constraints, stage by stage: the gap to stage k + 1, then the path
        ins = [zs[k], vs[k], T_of[k]] + ([zcs[k]] if degree else [])
        outs = fun(*ins)
        z_end, P = outs[0], outs[1]
        opti.subject_to(zs[k + 1] == z_end)
        if min_time:
            opti.subject_to(tzs[k + 1] == tzs[k])
        if peak:
            opti.subject_to(pks[k + 1] == pks[k])
        if min_time and k == 0:  # after the first gap: before it, Fatrop's detection would
            # take tz_0 for a stage of its own
            opti.subject_to(opti.bounded(tz_lo, tzs[0], p.max_time_s / sc.T_ref))
        if eigenaxis and p.maneuver == "slew" and k > 0:
            for row in eigenaxis_rows(p, xo + xs * zs[k]):
                opti.subject_to(row == 0)
        opti.subject_to(opti.bounded(-ub, vs[k], ub))
        if degree:
            opti.subject_to(outs[2] == 0)
        if thermal:
            n = m.n_pairs
            per = 3 * n + 1
            dz = ca.vertcat(*[P[j * per : j * per + n] for j in range(npts)])
            powers = ca.vertcat(*[P[j * per + n] for j in range(npts)])
            kn_hi = ca.vertcat(*[P[j * per + n + 1 : j * per + 2 * n + 1] for j in range(npts)])
            kn_lo = ca.vertcat(*[P[j * per + 2 * n + 1 : (j + 1) * per] for j in range(npts)])
            opti.subject_to(opti.bounded(-mg, dz, mg))
            opti.subject_to(powers <= mg)
            opti.subject_to(kn_hi <= mg)
            opti.subject_to(kn_lo >= 2 - mg)
            power_rows.append(powers)
            if peak:
                opti.subject_to(powers <= pks[k])
    Z = ca.horzcat(*zs)
    V = ca.horzcat(*vs)
    X = ca.repmat(xo, 1, N + 1) + ca.repmat(xs, 1, N + 1) * Z
    U = ca.repmat(ca.DM(sc.u_sc), 1, N) * V
    for row in terminal_rows(p, X[:, N], sc, quiescent):
        opti.subject_to(row)

    reg = EPS_U * sum(ca.sumsqr(v) for v in vs) / N
    if min_time:
        J = tzs[0] + reg
    elif p.objective == "min_energy":
        J = (
            sum(pw[0] for pw in power_rows) / N if thermal else sum(ca.sumsqr(v) for v in vs) / N
        ) + reg
    else:
        J = pks[0] + reg
    opti.minimize(J)
    tz = tzs[0] if min_time else None
    T = T_of[0]
    return Transcription(opti, Z, V, tz, T, X, U, sc, {})


__all__ = ["build_stagewise"]
