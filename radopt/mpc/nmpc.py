"""Full nonlinear MPC on the attitude + vane/TED thermal model, solving for pair currents.

Single-shooting Gauss-Newton real-time iteration (RTI): each step linearises the rollout of
the one CasADi model from the measured state along the shifted previous plan, forms the
least-squares QP in the current increments (states eliminated by the stage sensitivities, i.e.
a condensed QP that exploits the stage structure) and solves it with DAQP, a dual active-set
solver, once. The same NLP can be solved to convergence by IPOPT (mode="ipopt"), the
reference the RTI is measured against.

Residuals (all O(1)): attitude error vec(q_ref* (x) q_k) / theta_s, rate error
(w_k - w_ref) / w_s, current / I_s and current increments. Constraints at every node:
|dT| <= dT_max - dT_uncertainty (so the bound holds for the truth the estimate may miss),
total power <= P_max (with the command of the interval held to its end), the Knudsen
band (only for temperature-dependent gases; for hard spheres Kn is fixed by the sealed
chamber's density), |I| <= I_max.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from radopt.dynamics.integrators import rk4_step
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import quat_multiply
from radopt.mpc.base import (
    SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS,
    Controller,
    Reference,
    StepResult,
    stage_references,
)
from radopt.mpc.observer import ResidualTorqueObserver
from radopt.mpc.settings import NmpcSettings
from radopt.physics.vane_thermal import (
    TedArrays,
    pair_command_power_coefficients,
    pair_current_for_power_A,
    power_limit_scale,
)
from radopt.status import SolveStatus, status_from_daqp, status_from_ipopt


def _param_offset(name: str) -> int:
    """Index of a field in the ModelParams vector."""
    from dataclasses import fields

    k = 0
    t = ModelParams(inertia_kgm2=np.eye(3))  # the layout does not depend on the values
    for f in fields(ModelParams):
        if f.name == name:
            return k
        k += np.atleast_1d(np.asarray(getattr(t, f.name))).size
    raise KeyError(name)


def stage_terms(m: AttitudeModel, s: NmpcSettings, Phi, x, v, v_prev, pv, qrc, wr, wq):
    """One interval of the NLP (shared by FullNMPC and the structured NMPC).

    From the state x at the interval's start, the scaled command v held over it and the one
    before (v_prev): (x at the end, residuals, constraints, their lower and upper bounds);
    residuals and constraints are lists of CasADi expressions, the bounds lists of floats.
    """
    lay, n = m.layout, m.n_pairs
    names = m.output_names
    i_pow, i_kn = names.index("power_W"), names.index("knudsen")
    thermal_kn = any(not p.gas.is_hard_sphere for p in m.sc.pairs)
    mg = 1.0 - s.margin
    uk = v * s.current_scale_A
    res, g, lbg, ubg = [], [], [], []
    y0 = m.outputs(x, uk, pv)
    x, _ = Phi(x, uk, pv, s.dt_s)
    y1 = m.outputs(x, uk, pv)
    qe = quat_multiply(qrc, lay.quaternion(x))
    e_sp = wr / ca.sqrt(ca.dot(wr, wr) + 1e-30)  # smooth at wr = 0 (no NaN gradient)
    # rate mode: the spin axis's inertial direction, v x a with v = R(qe)' a (the attitude
    # error across the spin axis; its phase about the axis stays free)
    qec = ca.vertcat(qe[0], -qe[1], -qe[2], -qe[3])
    v_dir = quat_multiply(quat_multiply(qec, ca.vertcat(0, e_sp)), qe)[1:4]
    # ... in spins up to SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS (faster ones track the rate only)
    slow = ca.if_else(ca.dot(wr, wr) <= SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS**2, 1, 0)
    res.append(
        ca.vertcat(
            wq * s.w_attitude * qe[1:4] / s.theta_scale_rad,
            (1 - wq) * slow * s.w_attitude * ca.cross(v_dir, e_sp) / s.theta_scale_rad,
        )
    )
    # rate error; in rate mode the axes across the spin count w_transverse times more,
    # since their integral is the wander of the spin axis in inertial space
    de = (lay.rate_radps(x) - wr) / s.rate_scale_radps
    de_par = ca.dot(e_sp, de) * e_sp
    k_tr = 1 + (1 - wq) * (s.w_transverse - 1)
    res.append(s.w_rate * (de_par + k_tr * (de - de_par)))
    # attitude mode: soft cap on the rate, so a short horizon never outruns the
    # thermal lag (hinge, piecewise linear: fine for Gauss-Newton)
    over = ca.fmax(ca.fabs(lay.rate_radps(x) - wr) - s.rate_cap_radps, 0)
    over = over / s.rate_cap_radps
    res.append(wq * s.w_rate_cap * over)
    # ca.sqrt: the settings may be CasADi symbols (the structured NMPC's compiled stage)
    res.append(ca.sqrt(s.w_current) * v)
    res.append(ca.sqrt(s.w_current_rate) * (v - v_prev))
    # the bound holds for the true dT: the estimate may be dT_uncertainty_K off
    g.append(lay.dT_K(x) / (s.dT_max_K - s.dT_uncertainty_K))
    lbg += [-mg] * n
    ubg += [mg] * n
    for y in (y0, y1):
        g.append(y[i_pow] / s.power_max_W)
        lbg.append(-np.inf)
        ubg.append(mg)
    if thermal_kn:
        g.append(y1[i_kn] / s.knudsen[1])
        lbg += [-np.inf] * n
        ubg += [mg] * n
        g.append(y1[i_kn] / s.knudsen[0])
        lbg += [2 - mg] * n
        ubg += [np.inf] * n
    return x, res, g, lbg, ubg


def base_param_vector(params: ModelParams) -> np.ndarray:
    """params.to_vector() with the constant torque zeroed: the slot the observer's residual
    torque takes (model_param_vector)."""
    return params.with_(torque_const_Nm=np.zeros(3)).to_vector()


def model_param_vector(base, d_res):
    """The model's parameter vector (base: numbers or symbols, ModelParams.to_vector order)
    with the residual torque d_res (N m, symbolic) as its constant torque."""
    k_tc = _param_offset("torque_const_Nm")
    return ca.vertcat(base[:k_tc], d_res, base[k_tc + 3 :])


MODES = ("rti", "ipopt", "sqp-rti")
"""FullNMPC's solution routes: Gauss-Newton RTI (condensed QP, DAQP), IPOPT to convergence,
CasADi sqpmethod with one Gauss-Newton iteration a step (OSQP): the last two are peers."""


class FullNMPC(Controller):
    """Full thermal NMPC; mode 'rti' (one GN-SQP iteration per step) or 'ipopt'."""

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        settings: NmpcSettings,
        mode: str = "rti",
        control_dt_s: float | None = None,
    ) -> None:
        if model.actuator != "thermal" or model.controls != "pair":
            raise ValueError("FullNMPC needs the thermal model with one current per pair")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        settings = settings.for_spacecraft(model.sc)
        settings.check_dT_allowance()
        self.model, self.params, self.s, self.mode = model, params, settings, mode
        self.name = {"rti": "full-dense", "ipopt": "full-ipopt", "sqp-rti": "full-sqp-rti"}[mode]
        self.H, self.nu = settings.horizon, model.nu
        self.failed: list[int] = []
        self._p0 = base_param_vector(self.params)
        self._build()
        self.V = np.zeros((self.H, self.nu))  # scaled plan
        self.shift_every = max(1, int(round(settings.dt_s / control_dt_s))) if control_dt_s else 1
        self._steps = 0
        self._teds = TedArrays.from_teds([p.ted for p in model.sc.pairs])
        # the observer differentiates the rates of successive steps: the control interval
        self.obs = ResidualTorqueObserver(
            params.inertia_kgm2, control_dt_s or settings.dt_s, settings.observer_beta
        )

    def _build(self) -> None:
        m, s, H, nu = self.model, self.s, self.H, self.nu
        x0 = ca.SX.sym("x0", m.nx)
        V = ca.SX.sym("V", nu, H)
        qr = ca.SX.sym("q_ref", 4)  # the reference now (the structured NMPC's layout)
        wr = ca.SX.sym("w_ref", 3)
        wq = ca.SX.sym("w_q")  # attitude weight (0 when only the rate is tracked)
        Vprev = ca.SX.sym("u_prev", nu)
        d_res = ca.SX.sym("d_res", 3)  # residual torque estimate (observer), N m
        # the reference at the end of each interval (a moving one: nadir, a target) and
        # this moment's model parameters (the Sun, the nadir, the wind, the field)
        Qr = ca.SX.sym("q_ref_stages", 4, H)
        Wr = ca.SX.sym("w_ref_stages", 3, H)
        pb = ca.SX.sym("params", self._p0.size)
        pv = model_param_vector(pb, d_res)
        Phi = rk4_step(m.f, m.nx, m.nu, m.np, s.substeps)
        res, g = [], []
        x = x0
        lbg, ubg = [], []
        for k in range(H):
            q_k = Qr[:, k]
            qrc = ca.vertcat(q_k[0], -q_k[1], -q_k[2], -q_k[3])
            x, r_k, g_k, lb_k, ub_k = stage_terms(
                m, s, Phi, x, V[:, k], Vprev if k == 0 else V[:, k - 1], pv, qrc, Wr[:, k], wq
            )
            res += r_k
            g += g_k
            lbg += lb_k
            ubg += ub_k
        r = ca.vertcat(*res)
        gv = ca.vertcat(*g)
        v = ca.vec(V)
        P = ca.vertcat(x0, qr, wr, wq, Vprev, d_res, ca.vec(Qr), ca.vec(Wr), pb)
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        # one Jacobian of [r; g]: the rollout sensitivities are shared by both blocks
        nr = int(r.numel())
        Jall = ca.jacobian(ca.vertcat(r, gv), v)
        self.F = ca.Function("rti", [v, P], [r, Jall[:nr, :], gv, Jall[nr:, :]])
        self.ng = int(gv.numel())
        # zero-copy evaluation into NumPy buffers (converting CasADi matrices costs ~7 ms)
        self._buf, self._eval = self.F.buffer()
        self._v_in = np.zeros(int(v.numel()))
        self._p_in = np.zeros(int(P.numel()))
        self._buf.set_arg(0, memoryview(self._v_in))
        self._buf.set_arg(1, memoryview(self._p_in))
        self._outs = [np.zeros(self.F.sparsity_out(i).nnz()) for i in range(4)]
        for i, o in enumerate(self._outs):
            self._buf.set_res(i, memoryview(o))
        self._trip = [self.F.sparsity_out(i).get_triplet() for i in (1, 3)]
        self._shapes = [self.F.sparsity_out(i).shape for i in (1, 3)]
        self._set_current_cap()
        if self.mode == "ipopt":
            self._build_ipopt(v, P, r, gv)
        elif self.mode == "sqp-rti":
            self._build_sqp_rti(v, P, r, gv)

    def _set_current_cap(self) -> None:
        """Per-pair current box of the QP (A and scaled), from an equal share of P_max."""
        m, s = self.model, self.s
        n, mg = m.n_pairs, 1.0 - s.margin
        # Power is quadratic in the currents, which a QP cannot hold exactly. An equal share of
        # P_max per pair, with the Peltier term at dT_max, gives a per-pair current box that is
        # an inner (always feasible) polyhedral approximation of the power limit:
        # pair power at dT_max (Peltier term against the current) <= P_max / n.
        share = s.power_max_W * mg / n
        teds = TedArrays.from_teds([p.ted for p in m.sc.pairs])
        i_share = pair_current_for_power_A(teds, share, s.dT_max_K)
        self.current_cap_A = np.minimum(s.current_max_A * mg, i_share)
        self._vmax = self.current_cap_A / s.current_scale_A

    def _build_ipopt(self, v, P, r, gv) -> None:
        """IPOPT on the same NLP (mode "ipopt"): sum of squared residuals, same constraints."""
        nlp = {"x": v, "p": P, "f": ca.sumsqr(r), "g": gv}
        self.solver = ca.nlpsol(
            "nmpc_ipopt",
            "ipopt",
            nlp,
            {
                "print_time": False,
                "error_on_fail": False,
                "ipopt": {
                    "print_level": 0,
                    "sb": "yes",
                    "tol": 1e-8,
                    "max_iter": 200,
                    "bound_relax_factor": 0.0,
                    "mu_strategy": "adaptive",
                    "warm_start_init_point": "yes",
                },
            },
        )

    def _build_sqp_rti(self, v, P, r, gv) -> None:
        """CasADi's sqpmethod on the same NLP, one iteration a step (a peer of the RTI).

        Gauss-Newton Hessian 2 J'J (+1e-9 I, as the RTI) passed as the solver's Lagrangian
        Hessian; QPs by OSQP (tolerance 1e-8). One SQP iteration from the shifted plan is the
        real-time iteration, so "maximum iterations" is its normal exit.
        """
        vm = ca.MX.sym("v", v.numel())
        pm = ca.MX.sym("p", P.numel())
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", gv.numel())
        _, Jr, _, _ = self.F(vm, pm)
        Hgn = lam_f * (2.0 * ca.mtimes(Jr.T, Jr) + 1e-9 * ca.MX.eye(v.numel()))
        hess = ca.Function(
            "nlp_hess_l", [vm, pm, lam_f, lam_g], [Hgn], ["x", "p", "lam_f", "lam_g"], ["H"]
        )
        self.solver = ca.nlpsol(
            "nmpc_sqp_rti",
            "sqpmethod",
            {"x": v, "p": P, "f": ca.sumsqr(r), "g": gv},
            {
                "qpsol": "osqp",
                "qpsol_options": {
                    "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 10000},
                    "error_on_fail": False,
                },
                "max_iter": 1,
                "cache": {"nlp_hess_l": hess},
                "print_time": False,
                "print_header": False,
                "print_iteration": False,
                "print_status": False,
                "error_on_fail": False,
            },
        )

    def _evaluate(self, v0: np.ndarray, P: np.ndarray):
        """Residuals, constraints and their dense Jacobians at (v0, P)."""
        self._v_in[:] = v0
        self._p_in[:] = P
        self._eval()
        dense = []
        for (rows, cols), shape, nz in zip(
            self._trip, self._shapes, (self._outs[1], self._outs[3]), strict=True
        ):
            A = np.zeros(shape)
            A[rows, cols] = nz
            dense.append(A)
        return self._outs[0].copy(), dense[0], self._outs[2].copy(), dense[1]

    def condensed_qp(self, v0: np.ndarray, P: np.ndarray, lb: np.ndarray, ub: np.ndarray):
        """The RTI's condensed QP at v0: min 1/2 d'H d + f'd, bl <= [d; A d] <= bu (DAQP form)."""
        r, Jr, g, Jg = self._evaluate(v0, P)
        Hm = 2.0 * Jr.T @ Jr
        Hm[np.diag_indices_from(Hm)] += 1e-9
        f = 2.0 * Jr.T @ r
        bu = np.minimum(np.concatenate([ub - v0, self._ubg - g]), 1e30)
        bl = np.maximum(np.concatenate([lb - v0, self._lbg - g]), -1e30)
        return Hm, f, Jg, bl, bu

    def _rti_step(self, v0, P, lb, ub, info: dict) -> tuple[np.ndarray, SolveStatus]:
        """One Gauss-Newton QP from v0 (condensed, DAQP): the new plan and the QP's status."""
        import daqp

        Hm, f, Jg, bl, bu = self.condensed_qp(v0, P, lb, ub)
        dv, _, flag, qinfo = daqp.solve(
            np.ascontiguousarray(Hm),
            f,
            np.ascontiguousarray(Jg),
            bu,
            bl,
            np.zeros(bu.size, dtype=np.int32),
        )
        info["qp_iterations"] = int(qinfo.get("iterations", 0))
        status = status_from_daqp(flag)
        v = np.clip(v0 + np.asarray(dv), lb, ub) if status.usable else v0
        return v, status

    def set_failed(self, failed: list[int]) -> None:
        """Failed pairs get zero current in the plan (or the one set_failed_currents gave)."""
        self.failed = sorted(set(failed))

    def set_failed_currents(self, currents_A: dict[int, float]) -> None:
        """A failed pair's current in the plan: what it carries (a stuck TED), A."""
        self.failed_currents_A = {int(j): float(i) for j, i in currents_A.items()}

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ub = np.tile(self._vmax, (self.H, 1))
        lb = -ub
        if self.failed:
            lb[:, self.failed] = 0.0
            ub[:, self.failed] = 0.0
            stuck = getattr(self, "failed_currents_A", {})
            for j in self.failed:  # the plan flies a stuck TED at its current
                v = stuck.get(j, 0.0) / self.s.current_scale_A
                lb[:, j] = ub[:, j] = float(np.clip(v, -self._vmax[j], self._vmax[j]))
        # CasADi vec() is column-major over (nu, H): stage by stage
        return lb.ravel(), ub.ravel()

    def set_environment(self, params: ModelParams) -> None:
        """This moment's environment: the NLP takes the model parameters as inputs, and the
        disturbance observer subtracts the torque that same NLP predicts with them."""
        self.params = params
        self._p0 = base_param_vector(params)

    def nlp_parameters(self, x, ref: Reference, v_prev, d_res_Nm) -> np.ndarray:
        """The NLP's parameter vector: the state, the reference now (q, w rad/s, attitude
        weight), the previous scaled command, the residual torque (N m), then what
        _horizon_parameters adds."""
        track = [1.0 if ref.track_attitude else 0.0]
        extra = self._horizon_parameters(ref)
        return np.concatenate([x, ref.q, ref.w_radps, track, v_prev, d_res_Nm, extra])

    def _horizon_parameters(self, ref: Reference) -> np.ndarray:
        """The NLP's inputs after the reference now: the reference at the end of each
        interval (quaternions, then rates, column-major over the stages) and the model
        parameters."""
        Q, W = stage_references(ref, self.H, self.s.dt_s)
        return np.concatenate([Q.ravel(), W.ravel(), self._p0])

    def step(self, x_meas, t_s, ref: Reference) -> StepResult:
        """One RTI (or IPOPT) step from the measured state."""
        t0 = time.perf_counter()
        # warm start: shift the previous plan by one interval once a model interval has
        # passed (the model interval may span several control steps)
        self._steps += 1
        if self._steps >= self.shift_every:
            self._steps = 0
            Vg = np.vstack([self.V[1:], self.V[-1:]])
        else:
            Vg = self.V.copy()
        Vprev = self.V[0]
        # residual torque the model does not explain, estimated from the rate history
        y = self.model.evaluate_outputs(x_meas, Vprev * self.s.current_scale_A, self._p0)
        # the model's own disturbances (SRP; in orbit also gravity gradient, drag, the known
        # dipole) are in its prediction: the observer takes what is left
        d_res = self.obs.update(
            self.model.layout.rate_radps(x_meas), y["torque_Nm"] + y["disturbance_torque_Nm"]
        )
        self._ref_now = ref  # the structured NMPC carries a moving one over its stages
        P = self.nlp_parameters(x_meas, ref, Vprev, d_res)
        lb, ub = self._bounds()
        v0 = np.clip(Vg.ravel(), lb, ub)
        status = SolveStatus.OPTIMAL
        info: dict = {}
        if self.mode == "rti":
            v, status = self._rti_step(v0, P, lb, ub, info)
        else:
            sol = self.solver(x0=v0, p=P, lbx=lb, ubx=ub, lbg=self._lbg, ubg=self._ubg)
            st = self.solver.stats()
            info["iterations"] = int(st.get("iter_count", 0))
            v = np.asarray(sol["x"]).ravel()
            rs = str(st.get("return_status", ""))
            if self.mode == "sqp-rti" and rs == "Maximum_Iterations_Exceeded":
                rs = "Solve_Succeeded"  # one iteration is the real-time iteration
            status = status_from_ipopt(rs)
            if self.mode == "sqp-rti" and not np.all(np.isfinite(v)):
                status = SolveStatus.FAILED
        if status.usable:
            V = v.reshape(self.H, self.nu)
            # keep the stored plan consistent with what is applied (see _power_guard)
            scale = self._power_guard(V[0] * self.s.current_scale_A, x_meas)
            self.V = V * scale
            info["power_guard_scale"] = scale
        # the plan per control step: each model interval spans shift_every of them, and
        # self._steps of the current one have passed
        plan = np.repeat(self.V * self.s.current_scale_A, self.shift_every, axis=0)[self._steps :]
        dt_ms = (time.perf_counter() - t0) * 1e3
        return StepResult(plan[0].copy(), status, dt_ms, plan=plan.copy(), info=info)

    def _power_guard(self, i: np.ndarray, x: np.ndarray) -> float:
        """Scale (<= 1) that brings the command's true power at the measured temperatures
        within P_max.

        The QP sees power linearised along the plan; power is quadratic in the current, so a
        single RTI step can overshoot it.
        """
        lay = self.model.layout
        lin, quad = pair_command_power_coefficients(
            self._teds, lay.T_a_K(x), lay.T_b_K(x), self.params.sink_temperature_K
        )
        return power_limit_scale(lin, quad, i, self.s.power_max_W * (1 - self.s.margin))
