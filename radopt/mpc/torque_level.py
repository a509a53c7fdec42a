"""Torque-level controllers: quaternion PD and a linear MPC, both through the allocator.

Each step: attitude and rate errors from the measurement -> body torque (PD law, or a
condensed box-constrained QP over a horizon on the linearised attitude with a first-order
actuator lag, solved by DAQP) plus the model's SRP torque and the residual-torque observer's
estimate -> allocator (box, rate and power limits, failures) -> inner loop -> pair currents.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from radopt.allocation import make_allocator, problem_from_spacecraft
from radopt.allocation.attainable import attainable_set
from radopt.dynamics.disturbances import (
    aero_force_torque_body,
    gravity_gradient_torque_body,
    magnetic_torque_body,
    srp_force_torque_body,
)
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import inertial_to_body, quat_multiply
from radopt.mpc.base import (
    SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS,
    Controller,
    Reference,
    StepResult,
    StepStatus,
)
from radopt.mpc.inner_loop import InnerLoop
from radopt.mpc.observer import ResidualTorqueObserver
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K


def attitude_error_vector(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector (body axes) from q_ref to q, rad (2 vec(q_ref* (x) q))."""
    qe = quat_multiply(q_ref * np.array([1, -1, -1, -1]), q)
    if qe[0] < 0:
        qe = -qe
    return 2.0 * qe[1:]


def spin_axis_error_vector(q: np.ndarray, q_ref: np.ndarray, w_ref_radps) -> np.ndarray:
    """Small rotation (body axes, rad) across the spin axis a from its commanded inertial
    direction R(q_ref) a to the true one: v x a with v = R(q)' R(q_ref) a (the part of the
    attitude error across a; the phase about a is free in a spin). Zero without a spin and
    above SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS (radopt.mpc.base: a fast spin tracks its rate)."""
    w = np.asarray(w_ref_radps, dtype=float)
    n = float(np.linalg.norm(w))
    if n < 1e-12 or n > SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS:
        return np.zeros(3)
    a = w / n
    qe = quat_multiply(q_ref * np.array([1, -1, -1, -1]), q)  # q = q_ref (x) qe
    qc = qe * np.array([1, -1, -1, -1])
    v = quat_multiply(quat_multiply(qc, np.concatenate([[0.0], a])), qe)[1:]
    return np.cross(v, a)


class _TorqueLevelBase(Controller):
    """Shared parts: SRP feedforward, observer, allocator, inner loop."""

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        dt_s: float,
        *,
        allocator: str = "active-set",
        dT_rate_K_per_s: float | None = None,
        inner_tau_s: float = 3.0,
        current_max_A: float | None = None,  # A; None: the spacecraft's (sc.current_max_A)
        observer_beta: float = 0.05,
        dT_uncertainty_K: float = 0.0,  # K: how far the measured dT may be from the truth
        measurement_age_s: float = 0.0,  # s: how old the measured temperatures may be
    ) -> None:
        sc = model.sc
        self.model, self.params, self.dt = model, params, dt_s
        self.sc = sc
        self.J = params.inertia_kgm2
        kw = {}
        if dT_rate_K_per_s is not None:
            kw = {"rate_limit_K_per_s": np.full(sc.n_pairs, dT_rate_K_per_s), "dt_s": dt_s}
        self._alloc_kw = dict(kw, allocator=allocator)
        self.problem = problem_from_spacecraft(sc, **kw)
        self.alloc = make_allocator(self.problem, allocator)
        self.B = effectiveness_matrix_Nm_per_K(sc)
        # the power guard bounds the true power over each interval (hard limit, see InnerLoop)
        self.inner = InnerLoop(
            sc,
            dt_s,
            inner_tau_s,
            current_max_A,
            dT_uncertainty_K=dT_uncertainty_K,
            measurement_age_s=measurement_age_s,
        )
        self.obs = ResidualTorqueObserver(self.J, dt_s, observer_beta)
        self.u_prev = np.zeros(sc.n_pairs)
        self.failed: list[int] = []

    def set_failed(self, failed: list[int]) -> None:
        """Re-set the allocator on the remaining pairs (its set-up is done once per change).

        With every pair failed there is nothing to allocate: the command is zero current.
        """
        self.failed = sorted(set(failed))
        if len(self.failed) >= self.sc.n_pairs:
            self.alloc = None
            return
        self.problem = problem_from_spacecraft(
            self.sc,
            failed=self.failed,
            **{k: v for k, v in self._alloc_kw.items() if k != "allocator"},
        )
        self.alloc = make_allocator(self.problem, self._alloc_kw["allocator"])

    def srp_torque(self, q: np.ndarray) -> np.ndarray:
        """SRP torque the model predicts at attitude q, N m."""
        p = self.params
        if p.srp_pressure_N_per_m2 == 0 or not self.model.srp:
            return np.zeros(3)
        sun_B = inertial_to_body(q, p.sun_I)
        _, T = srp_force_torque_body(
            sun_B,
            self.sc.dimensions_m,
            self.sc.surface.specular,
            self.sc.surface.diffuse,
            self.sc.surface.cp_offset_m - self.sc.com_offset_m,
            p.srp_pressure_N_per_m2,
        )
        return np.asarray(T, dtype=float)

    def model_disturbance_torque(self, q: np.ndarray) -> np.ndarray:
        """Every disturbance torque the model predicts at attitude q, N m: SRP, and in orbit
        the gravity gradient, drag and the known dipole's (radopt.dynamics.disturbances)."""
        p, m = self.params, self.model
        tau = self.srp_torque(q)
        if p.gravity_gradient_gain_per_s2:
            tau = tau + gravity_gradient_torque_body(
                self.J, inertial_to_body(q, p.nadir_I), p.gravity_gradient_gain_per_s2
            )
        if m.aero and p.aero_pressure_N_per_m2:
            _, T = aero_force_torque_body(
                inertial_to_body(q, p.wind_I),
                self.sc.dimensions_m,
                self.sc.surface.cp_offset_m - self.sc.com_offset_m,
                p.aero_pressure_N_per_m2,
            )
            tau = tau + np.asarray(T, dtype=float)
        if m.magnetic and np.any(p.residual_dipole_Am2):
            tau = tau + magnetic_torque_body(
                p.residual_dipole_Am2, inertial_to_body(q, p.magnetic_field_I_T)
            )
        return np.asarray(tau, dtype=float)

    def _finish(self, tau_cmd, x_meas, t0, extra_info, plan=None) -> StepResult:
        lay = self.model.layout
        if self.alloc is None:  # every pair failed: zero current, reported as saturated
            info = dict(extra_info, torque_cmd_Nm=tau_cmd.tolist(), allocation="no_pairs_left")
            dt_ms = (time.perf_counter() - t0) * 1e3
            return StepResult(np.zeros(self.sc.n_pairs), StepStatus.SATURATED, dt_ms, info=info)
        res = self.alloc.solve(tau_cmd, self.u_prev)
        Ta, Tb = lay.T_a_K(x_meas), lay.T_b_K(x_meas)
        cur = self.inner.command(res.u_K, Ta - Tb, Ta, Tb)
        if self.failed:
            cur[self.failed] = 0.0
        self.u_prev = res.u_K
        dt_ms = (time.perf_counter() - t0) * 1e3
        st = res.status  # the allocation's (SATURATED from a heuristic is still usable)
        info = dict(
            extra_info,
            torque_cmd_Nm=tau_cmd.tolist(),
            allocation=res.status.value,
            allocation_us=res.solve_time_us,
            power_guard_scale=self.inner.last_scale,
        )
        return StepResult(cur, st, dt_ms, plan=plan, info=info)

    def _errors(self, x_meas, ref: Reference):
        lay = self.model.layout
        q, w = lay.quaternion(x_meas), lay.rate_radps(x_meas)
        tau_act = self.B @ lay.dT_K(x_meas)
        d_srp = self.model_disturbance_torque(q)
        d_res = self.obs.update(w, tau_act + d_srp)
        if ref.track_attitude:
            e = attitude_error_vector(q, ref.q)
        else:
            e = spin_axis_error_vector(q, ref.q, ref.w_radps)
        # a reference turning at w_ref needs w_ref x J w_ref to keep turning: fed forward
        # (as a disturbance to cancel, with the sign of one)
        d_ff = -ref.feedforward_torque_Nm(self.J)
        # a failed pair's torque (a stuck TED keeps its vanes apart) is not the allocator's to
        # give: cancelled as a disturbance by the pairs that still respond
        d_fail = self.B[:, self.failed] @ lay.dT_K(x_meas)[self.failed] if self.failed else 0.0
        return e, w - ref.w_radps, d_srp + d_res + d_ff + d_fail


class PDController(_TorqueLevelBase):
    """Quaternion PD (natural frequency wn, damping zeta per axis) + feedforward + allocator."""

    name = "pd"

    def __init__(
        self, model, params, dt_s, *, wn_radps: float = 0.15, zeta: float = 0.9, **kw
    ) -> None:
        super().__init__(model, params, dt_s, **kw)
        self.Kp = self.J * wn_radps**2
        self.Kd = self.J * 2 * zeta * wn_radps

    def step(self, x_meas, t_s, ref: Reference) -> StepResult:
        """PD torque, then allocation and the inner loop."""
        t0 = time.perf_counter()
        e, de, d = self._errors(x_meas, ref)
        tau = -self.Kp @ e - self.Kd @ de - d
        return self._finish(tau, x_meas, t0, {})


class TorqueMPC(_TorqueLevelBase):
    """Linear MPC on the attitude error with a first-order actuator lag, then the allocator."""

    name = "torque"

    def __init__(
        self,
        model,
        params,
        dt_s,
        *,
        horizon: int = 20,
        model_dt_s: float | None = None,
        lag_s: float = 1.5,
        w_att: float = 1.0,
        w_rate: float = 1.0,
        w_tau: float = 1e3,
        torque_box_Nm: np.ndarray | None = None,
        **kw,
    ) -> None:
        super().__init__(model, params, dt_s, **kw)
        self.H = horizon
        J_inv = np.linalg.inv(self.J)
        # x = [theta (3), w (3), tau_a (3)], u = tau_cmd (3); continuous then exact ZOH
        Ac = np.zeros((9, 9))
        Ac[0:3, 3:6] = np.eye(3)
        Ac[3:6, 6:9] = J_inv
        Ac[6:9, 6:9] = -np.eye(3) / lag_s
        Bc = np.zeros((9, 3))
        Bc[6:9, :] = np.eye(3) / lag_s
        Ec = np.zeros((9, 3))
        Ec[3:6, :] = J_inv  # known disturbance torque
        # the prediction interval may be longer than the control interval, so a fast loop
        # keeps a horizon of horizon x model_dt_s seconds; the first torque is applied now
        dt_m = dt_s if model_dt_s is None else float(model_dt_s)
        M = sla.expm(np.block([[Ac, np.hstack([Bc, Ec])], [np.zeros((6, 15))]]) * dt_m)
        Ad, Bd, Ed = M[:9, :9], M[:9, 9:12], M[:9, 12:15]
        # torque scale: the allocator's authority; scaled variables are O(1)
        if torque_box_Nm is None:
            torque_box_Nm = 0.5 * attainable_set(self.problem, n_dirs=400).axis_authority_Nm
        self.tau_box = np.asarray(torque_box_Nm, dtype=float)
        ts = self.tau_box
        th_s = 4.85e-6  # 1 arcsec
        w_s = th_s / 10.0
        # prediction x_k = Phi_k x0 + Gam_k U + Dk d
        n, H = 9, horizon
        Phi = np.zeros((H * n, n))
        Gam = np.zeros((H * n, 3 * H))
        Dd = np.zeros((H * n, 3))
        Ak = np.eye(n)
        for k in range(H):
            Ak = Ad @ Ak
            Phi[k * n : (k + 1) * n] = Ak
            for j in range(k + 1):
                Gam[k * n : (k + 1) * n, 3 * j : 3 * j + 3] = (
                    np.linalg.matrix_power(Ad, k - j) @ Bd * ts[None, :]
                )
            Dd[k * n : (k + 1) * n] = sum(np.linalg.matrix_power(Ad, i) for i in range(k + 1)) @ Ed
        Wd = np.tile(
            np.concatenate([np.full(3, w_att / th_s**2), np.full(3, w_rate / w_s**2), np.zeros(3)]),
            H,
        )
        self.Phi, self.Gam, self.Dd = Phi, Gam, Dd
        self.Hq = 2 * (Gam.T @ (Wd[:, None] * Gam) + w_tau * np.eye(3 * H))
        self.GW = Gam.T * Wd[None, :]
        self.tau_a_est = np.zeros(3)
        self._ub = np.ones(3 * H)

    def step(self, x_meas, t_s, ref: Reference) -> StepResult:
        """Condensed QP for the torque sequence, first torque to the allocator."""
        import daqp

        t0 = time.perf_counter()
        e, de, d = self._errors(x_meas, ref)
        n = self.sc.n_pairs
        tau_a = self.B @ self.model.layout.dT_K(x_meas)
        x0 = np.concatenate([e, de, tau_a])
        free = self.Phi @ x0 + self.Dd @ d
        f = 2 * self.GW @ free
        v, _, flag, info = daqp.solve(
            self.Hq,
            f,
            np.zeros((0, 3 * self.H)),
            self._ub,
            -self._ub,
            np.zeros(3 * self.H, dtype=np.int32),
        )
        if flag != 1:
            return StepResult(
                np.zeros(n),
                StepStatus.FAILED,
                (time.perf_counter() - t0) * 1e3,
                info={"qp_flag": int(flag)},
            )
        tau = np.asarray(v[:3]) * self.tau_box
        return self._finish(tau, x_meas, t0, {"qp_iterations": int(info.get("iterations", 0))})
