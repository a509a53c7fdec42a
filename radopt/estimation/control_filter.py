"""Control filter: the state a controller acts on, fused on the one model's dynamics.

The MEKF (attitude determination) propagates on the gyro alone. With the shipped gyro (ARW
4.4e-5 rad/s^0.5) the rate it implies is noisy over the seconds to minutes in which the
vanes can act, and a controller fed the MEKF's attitude and the gyro's rate sees two
stories that do not agree: the rate filter's error (about 7e-6 rad/s, correlated over
~40 s) integrates to tens of arcsec, and the residual-torque observer, differencing those
rates, sees torque noise of several times the SRP torque. That is what made every
controller add 35-340 % to the knowledge error.

A spacecraft's attitude, rate and disturbance are tied by its dynamics, which the model
knows up to a slowly varying residual. This filter carries them together (LQG reasoning:
the controller's state estimate is the Kalman filter of the plant the controller is
designed on), with the MEKF's attitude and the gyro's mean rate as measurements:

    state     q (body -> inertial), w (rad/s), d (unmodelled acceleration, rad/s^2, body)
    predict   w' = wdot(x, u, p) + d          (wdot: the rate rows of model.f)
              q' = q (x) exp(w_mid dt)        (w_mid: the mean of w before and after)
    error     dx = [dtheta, dw, dd],  F = [[-[w x], I, 0], [0, dwdot/dw, I], [0, 0, 0]]
              Phi, Q = Van Loan's exp([[-F, G Qc G'], [0, F']] dt)   (Qc = diag(q_w^2, q_d^2))
    update    z_att = log(q* (x) q_mekf),    R = kappa P_mekf             (H = [I 0 0])
              z_rate = gyro mean - bias,     R = s_v^2 / dt + s_bias^2   (H = [0 I 0])

q_w (rad/s^1.5) is white unmodelled torque / J (the actuator torque behind the thermistors'
mK knowledge of dT), q_d (rad/s^2.5) the random walk of the slowly changing residual (model
mismatch, SRP as the attitude changes). kappa > 1 inflates the MEKF's covariance for the
correlation of its error between control steps (it is a filtered signal, not white).

The MEKF's error stays the knowledge error (attitude determination, ECSS AKE); this filter
is part of the controller, a model-based low-pass on what it reacts to. Its own error is
reported beside the knowledge (summary "estimation" -> "control_filter": los_rms_arcsec,
total_rms_arcsec).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
from scipy.linalg import expm

from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.estimation.rotation import qmul, qnormalise, quat_exp, quat_log, skew
from radopt.settings import Settings, setting

CORRELATION_S = 1.0
"""Time over which the MEKF's attitude error stays correlated, s (a few star-tracker periods at
5 Hz): the control filter fuses at most one independent MEKF estimate per CORRELATION_S."""


@dataclass(frozen=True)
class ControlFilterConfig(Settings):
    """Tuning of the control filter ([control_filter]; module docstring), SI."""

    TABLE: ClassVar[str] = "control_filter"

    enabled: bool = setting(
        True, "fly the controllers on the model-based control filter (false: on the estimate)"
    )
    rate_noise_radps_per_sqrt_s: float = setting(
        1.0e-6, "unmodelled torque / inertia, white (q_w)", "rad/s^1.5", lo=0.0, hi=1.0
    )
    disturbance_noise_radps2_per_sqrt_s: float = setting(
        1.0e-9, "random walk of the residual acceleration (q_d)", "rad/s^2.5", lo=0.0, hi=1.0
    )
    attitude_covariance_inflation: float = setting(
        1.0, "factor on the estimator's attitude covariance (kappa)", "1", lo=1.0, hi=1e6
    )


class ControlFilter:
    """Attitude, rate and residual acceleration on the model's dynamics (module docstring)."""

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        x0: np.ndarray,
        P_attitude0_rad2: np.ndarray,
        sigma_rate0_radps: float,
        config: ControlFilterConfig,
    ) -> None:
        lay = model.layout
        x = ca.SX.sym("x", model.nx)
        u = ca.SX.sym("u", model.nu)
        p = ca.SX.sym("p", model.np)
        wdot = model.f(x, u, p)[lay.w]
        # d wdot / d w: the gyroscopic coupling (nutation in a spin) enters the error dynamics
        jw = ca.jacobian(wdot, x)[:, lay.w]
        self._wdot = ca.Function("cf_wdot", [x, u, p], [wdot, jw])
        self._p = params.to_vector()
        self.layout = lay
        self.config = config
        x0 = np.asarray(x0, dtype=float)
        self.q = qnormalise(lay.quaternion(x0).astype(float))
        self.w = np.array(lay.rate_radps(x0), dtype=float)
        self.d = np.zeros(3)
        P = np.zeros((9, 9))
        P[:3, :3] = np.asarray(P_attitude0_rad2, dtype=float)
        P[3:6, 3:6] = np.eye(3) * float(sigma_rate0_radps) ** 2
        P[6:, 6:] = np.eye(3) * (1e-7) ** 2  # a residual of up to ~4e-9 N m on 0.04 kg m^2
        self.P = P

    @property
    def sigma_attitude_rad(self) -> np.ndarray:
        """1-sigma of the attitude per body axis, rad."""
        return np.sqrt(np.maximum(np.diag(self.P)[:3], 0.0))

    def predict(self, x_est: np.ndarray, u, dt_s: float) -> None:
        """Carry the state dt_s ahead with command u (temperatures from x_est)."""
        if dt_s <= 0 or u is None:
            return
        lay = self.layout
        x = lay.with_rate(lay.with_attitude(np.asarray(x_est, dtype=float), self.q), self.w)
        wd, jw = self._wdot(x, np.asarray(u, dtype=float), self._p)
        wd = np.asarray(wd).ravel()
        jw = np.asarray(jw)
        w_new = self.w + dt_s * (wd + self.d)
        w_mid = 0.5 * (self.w + w_new)
        F = np.zeros((9, 9))
        F[:3, :3] = -skew(w_mid)
        F[:3, 3:6] = np.eye(3)
        F[3:6, 3:6] = jw
        F[3:6, 6:] = np.eye(3)
        Qc = np.zeros((9, 9))
        Qc[3:6, 3:6] = np.eye(3) * self.config.rate_noise_radps_per_sqrt_s**2
        Qc[6:, 6:] = np.eye(3) * self.config.disturbance_noise_radps2_per_sqrt_s**2
        M = np.zeros((18, 18))
        M[:9, :9] = -F
        M[:9, 9:] = Qc
        M[9:, 9:] = F.T
        E = expm(M * dt_s)
        Phi = E[9:, 9:].T
        Q = Phi @ E[:9, 9:]
        self.P = Phi @ self.P @ Phi.T + 0.5 * (Q + Q.T)
        self.q = qnormalise(qmul(self.q, quat_exp(w_mid * dt_s)))
        self.w = w_new

    def _update(self, z: np.ndarray, H: np.ndarray, R: np.ndarray) -> None:
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        dx = K @ z
        IKH = np.eye(9) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T
        self.P = 0.5 * (self.P + self.P.T)
        self.q = qnormalise(qmul(self.q, quat_exp(dx[:3])))
        self.w = self.w + dx[3:6]
        self.d = self.d + dx[6:]

    def update_attitude(
        self, q_meas: np.ndarray, P_meas_rad2: np.ndarray, interval_s: float = 1.0
    ) -> None:
        """Fuse an attitude estimate (the MEKF's) with covariance P_meas (body axes).

        interval_s: the time since the last fusion. The MEKF's error is correlated over about
        CORRELATION_S, so fused more often its covariance is inflated by CORRELATION_S /
        interval_s: the information taken per second does not depend on the control rate.
        """
        z = quat_log(qmul(np.array([self.q[0], *-self.q[1:]]), np.asarray(q_meas, float)))
        H = np.zeros((3, 9))
        H[:, :3] = np.eye(3)
        k = self.config.attitude_covariance_inflation * max(1.0, CORRELATION_S / interval_s)
        R = k * np.asarray(P_meas_rad2, dtype=float)
        self._update(z, H, R + np.eye(3) * 1e-24)

    def update_rate(self, w_meas_radps: np.ndarray, R_radps2) -> None:
        """Fuse a measured body rate (bias-corrected gyro mean) with variance R (per axis)."""
        z = np.asarray(w_meas_radps, dtype=float) - self.w
        H = np.zeros((3, 9))
        H[:, 3:6] = np.eye(3)
        self._update(z, H, np.diag(np.asarray(R_radps2, dtype=float) * np.ones(3)))

    def state(self, x_est: np.ndarray) -> np.ndarray:
        """x_est with this filter's attitude and rate."""
        lay = self.layout
        return lay.with_rate(lay.with_attitude(np.asarray(x_est, dtype=float), self.q), self.w)
