"""Extended Kalman filter on the vane temperatures, built on the one model f(x, u, p).

State T = [T_a (n), T_b (n)] (K, the layout's order). Prediction over dt with the command u
held (zero-order hold, as on the plant) integrates the thermal part of
``AttitudeModel.f`` by classical RK4 in substeps of at most max_substep_s, with the attitude
and rate held (the vane equations do not depend on them); the transition Jacobian
A = dT+/dT of the RK4 step comes from CasADi (``ca.jacobian``), so there is no second copy
of the thermal equations:
  T+ = RK4(T, u, p, h),  P+ = A P A' + q_T^2 dt I.
q_T (K/s^(1/2), EstimatorConfig.thermal_process_noise_K_per_sqrt_s) is a per-vane random
walk that stands for what the model gets wrong (plant mismatch in conductances, TED
parameters, sink temperature); the default 1e-3 K/s^(1/2) lets the filter follow a model
error of ~1e-3 K/s with a lag of a few seconds at 5 mK / 1 Hz thermistors (docs/estimation.md).
Update with one thermistor per vane: z = T_m - T, H = I, R = (sigma_K^2 + d^2/12) I,
K = P (P + R)^-1, Joseph form, symmetrised.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from radopt.dynamics.integrators import rk4_step
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.errors import InputError

__all__ = ["ThermalFilter", "thermal_step_function"]

SIGMA_FLOOR_K = 1e-6
"""Smallest thermistor 1-sigma the filter uses (keeps R positive definite), K."""


def thermal_step_function(model: AttitudeModel, *, with_inputs: bool = False) -> ca.Function:
    """CasADi Function (T, u, p, h) -> (T+, dT+/dT[, dT+/du]): one RK4 step of the thermal part.

    T (2n) vane temperatures [T_a, T_b] in K, u the model's controls, p the parameter vector,
    h the step in s. with_inputs adds B = dT+/du (K/A for currents), for the fault filter
    (radopt.fdir), which estimates the currents the TEDs really carry.
    """
    lay = model.layout
    if not lay.thermal:
        raise InputError("the thermal filter needs the thermal actuator (vane temperatures)")
    n = lay.n_pairs
    T = ca.SX.sym("T", 2 * n)
    u = ca.SX.sym("u", model.nu)
    p = ca.SX.sym("p", model.np)
    h = ca.SX.sym("h")

    # the model's own RK4 step (radopt.dynamics.integrators); the vane rows of f do not
    # depend on the attitude or the rate, so any fixed pair serves as their input
    step = rk4_step(model.f, model.nx, model.nu, model.np, 1)
    q, w = ca.DM([1.0, 0.0, 0.0, 0.0]), ca.DM.zeros(3)
    x_next = step(lay.pack(q, w, T[:n], T[n:]), u, p, h)[0]
    T_next = x_next[lay.T]
    A = ca.jacobian(T_next, T)
    outputs = [T_next, A] + ([ca.jacobian(T_next, u)] if with_inputs else [])
    return ca.Function(
        "thermal_rk4",
        [T, u, p, h],
        outputs,
        ["T", "u", "p", "h"],
        ["T_next", "A"] + (["B"] if with_inputs else []),
    )


class ThermalFilter:
    """EKF on the 2n vane temperatures (module docstring).

    model: the AttitudeModel (thermal actuator); params: the filter's ModelParams (the
    controller's belief, not the plant's); T0_K (2n) initial estimate; sigma0_K its 1-sigma;
    process_noise_K_per_sqrt_s q_T; max_substep_s the longest RK4 step.
    """

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        T0_K,
        sigma0_K: float = 0.05,
        *,
        process_noise_K_per_sqrt_s: float = 1e-3,
        max_substep_s: float = 1.0,
        t0_s: float = 0.0,
    ) -> None:
        self.model = model
        self.n = 2 * model.layout.n_pairs
        T0 = np.asarray(T0_K, dtype=float).ravel()
        if T0.shape != (self.n,) or not np.all(np.isfinite(T0)):
            raise InputError(
                f"ThermalFilter T0_K must be {self.n} finite temperatures, got shape {T0.shape}"
            )
        if not (sigma0_K > 0 and max_substep_s > 0 and process_noise_K_per_sqrt_s >= 0):
            raise InputError(
                "ThermalFilter: sigma0_K and max_substep_s must be > 0, the process noise >= 0"
            )
        self._F = thermal_step_function(model)
        self._p = params.to_vector()
        self._T = T0.copy()
        self._P = np.eye(self.n) * sigma0_K**2
        self.q_T = float(process_noise_K_per_sqrt_s)
        self.max_substep_s = float(max_substep_s)
        self.t_s = float(t0_s)

    @property
    def T_K(self) -> np.ndarray:
        """Estimated vane temperatures [T_a, T_b], K (copy)."""
        return self._T.copy()

    @property
    def P(self) -> np.ndarray:
        """Covariance of the temperature estimate (2n x 2n), K^2 (copy)."""
        return self._P.copy()

    @property
    def sigma_K(self) -> np.ndarray:
        """1-sigma of every vane temperature, K."""
        return np.sqrt(np.diag(self._P))

    def _integrate(self, T, u, dt_s, jacobian=True):
        k = max(1, int(np.ceil(dt_s / self.max_substep_s - 1e-9)))
        h = dt_s / k
        A = np.eye(self.n) if jacobian else None
        for _ in range(k):
            Tn, Ak = self._F(T, u, self._p, h)
            T = np.asarray(Tn).ravel()
            if jacobian:
                A = np.asarray(Ak) @ A
        return T, A

    def predict(self, u, dt_s: float) -> None:
        """Advance by dt_s with the command u held: T = RK4(T), P = A P A' + q_T^2 dt I."""
        dt = float(dt_s)
        if dt < 0 or not np.isfinite(dt):
            raise InputError(f"ThermalFilter.predict: dt_s must be >= 0, got {dt_s!r}")
        if dt == 0:
            return
        u = np.asarray(u, dtype=float).ravel()
        if u.shape != (self.model.nu,):
            raise InputError(
                f"ThermalFilter.predict: u must have {self.model.nu} channels, got {u.size}"
            )
        self._T, A = self._integrate(self._T, u, dt)
        P = A @ self._P @ A.T
        P[np.diag_indices(self.n)] += self.q_T**2 * dt
        self._P = 0.5 * (P + P.T)
        self.t_s += dt

    def update(self, T_meas_K, variance_K2: float) -> np.ndarray:
        """Thermistor update (H = I, R = variance I, Joseph form); returns the residual, K."""
        z = np.asarray(T_meas_K, dtype=float).ravel() - self._T
        if z.shape != (self.n,):
            raise InputError(f"ThermalFilter.update: need {self.n} readings, got {z.size}")
        r = max(float(variance_K2), SIGMA_FLOOR_K**2)
        P = self._P
        S = P + r * np.eye(self.n)
        K = np.linalg.solve(S, P).T  # P S^-1, S and P symmetric
        self._T = self._T + K @ z
        IK = np.eye(self.n) - K
        P = IK @ P @ IK.T + r * (K @ K.T)
        self._P = 0.5 * (P + P.T)
        return z
