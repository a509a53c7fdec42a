"""What the controller is shown: the estimated state from the sensors, or the truth.

``AttitudeEstimator`` combines the MEKF (star tracker + gyro: attitude, gyro bias) and the
thermal EKF (thermistors + commanded currents: vane temperatures) and returns a full state
in the model's layout, x = layout.pack(q, w, T_a, T_b) with w the bias-corrected gyro rate
(averaged over the gyro intervals received since the previous call), together with the
filters' 1-sigma and the estimated bias. ``type = "truth"`` passes the true state through.

``knowledge_report`` turns a run's samples into the report keys (docs/estimation.md):
knowledge error e = log(q_est* (x) q_true) (body-axis rotation vector), its RMS per axis and
its largest angle in arcsec, the filter's mean 1-sigma, the mean NEES e' P_att^-1 e (3 for a
consistent filter) and the RMS of the bias-estimate error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from radopt.dynamics.integrators import rk4_step
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.errors import InputError
from radopt.estimation.config import EstimatorConfig, SensorConfig
from radopt.estimation.mekf import Mekf, initial_covariance
from radopt.estimation.rate_filter import RateFilter
from radopt.estimation.rotation import attitude_errors_rad
from radopt.estimation.sensors import (
    GyroMeasurement,
    Measurement,
    StarTrackerMeasurement,
    ThermistorMeasurement,
)
from radopt.estimation.thermal_filter import ThermalFilter
from radopt.units import ARCSEC_RAD

__all__ = [
    "REPORT_KEYS",
    "AttitudeEstimator",
    "EstimationRecorder",
    "StateEstimate",
    "knowledge_report",
]

_EPS_S = 1e-9
_ORDER = {GyroMeasurement: 0, StarTrackerMeasurement: 1, ThermistorMeasurement: 2}

REPORT_KEYS = (
    "estimator",
    "knowledge_rms_arcsec",
    "knowledge_max_arcsec",
    "filter_sigma_arcsec",
    "nees_mean",
    "bias_error_rms_radps",
)
"""Keys of knowledge_report, in order."""


@dataclass(frozen=True)
class StateEstimate:
    """Estimated state at t_s in the model's layout, with the filters' uncertainty (SI).

    x: full state (q, w rad/s, T_a K, T_b K); P_attitude_rad2 (3x3) and sigma_attitude_rad
    (3): attitude error covariance and 1-sigma about the body axes; bias_radps and
    sigma_bias_radps: the gyro bias estimate; sigma_T_K: 1-sigma of [T_a, T_b] (None without
    vane temperatures). For ``truth`` every sigma is zero.
    """

    t_s: float
    x: np.ndarray
    P_attitude_rad2: np.ndarray
    sigma_attitude_rad: np.ndarray
    bias_radps: np.ndarray
    sigma_bias_radps: np.ndarray
    sigma_T_K: np.ndarray | None
    estimator: str


class AttitudeEstimator:
    """Estimator facade: MEKF + thermal EKF, or the truth (module docstring).

    config: EstimatorConfig; sensors: the filters' model of the sensors (usually the same
    SensorConfig the plant's SensorSuite uses); model and params: the controller's model and
    parameters (the thermal filter's prediction); x0: the initial estimate (default
    model.initial_state()); t0_s: its time; bias0_radps: initial bias estimate.

    Per control step, after ``SensorSuite.sample(t, x_true)``: ``update(t, measurements,
    u_applied)`` with the command held over the step that just ended; it returns the
    StateEstimate at t.
    """

    def __init__(
        self,
        config: EstimatorConfig,
        sensors: SensorConfig,
        model: AttitudeModel,
        params: ModelParams | None = None,
        x0=None,
        *,
        t0_s: float = 0.0,
        bias0_radps=(0.0, 0.0, 0.0),
    ) -> None:
        self.config, self.sensors, self.model = config, sensors, model
        self.params = params if params is not None else model.nominal_params()
        self.layout = model.layout
        x0 = model.initial_state() if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (model.nx,):
            raise InputError(f"AttitudeEstimator x0 must have {model.nx} entries, got {x0.shape}")
        self.t_s = float(t0_s)
        self._rk4: ca.Function | None = None
        self.mekf: Mekf | None = None
        self.thermal: ThermalFilter | None = None
        self._pending: list[StarTrackerMeasurement] = []
        lay = self.layout
        if config.type == "mekf":
            P0 = initial_covariance(
                config.initial_attitude_sigma_rad, config.initial_bias_sigma_radps
            )
            q0 = lay.quaternion(x0)
            self.mekf = Mekf(
                sensors,
                q0 / np.linalg.norm(q0),
                bias0_radps,
                P0,
                t0_s=t0_s,
                rate0_radps=lay.rate_radps(x0),
            )
            if lay.thermal:
                self.thermal = ThermalFilter(
                    model,
                    self.params,
                    np.concatenate([lay.T_a_K(x0), lay.T_b_K(x0)]),
                    config.initial_temperature_sigma_K,
                    process_noise_K_per_sqrt_s=config.thermal_process_noise_K_per_sqrt_s,
                    t0_s=t0_s,
                )
        self._w = np.array(lay.rate_radps(x0), dtype=float)
        self.rate: RateFilter | None = None
        if config.type == "mekf":
            self.rate = RateFilter(
                model,
                self.params,
                self._w,
                sensors.gyro.arw_rad_per_sqrt_s / np.sqrt(sensors.gyro.period_s),
                config.rate_process_noise_radps_per_sqrt_s,
            )
        self._x_prev = np.array(x0, dtype=float)
        self.last_gyro_mean: tuple[np.ndarray, np.ndarray] | None = None  # rate, variance
        self._estimate = self._make_estimate(x0) if config.type == "mekf" else None

    @property
    def type(self) -> str:
        """``"mekf"`` or ``"truth"``."""
        return self.config.type

    @property
    def estimate(self) -> StateEstimate | None:
        """The last StateEstimate (None for ``truth`` before the first update)."""
        return self._estimate

    # -- per step --------------------------------------------------------------------------------
    def update(
        self,
        t_s: float,
        measurements: Sequence[Measurement],
        u_applied=None,
        x_true=None,
    ) -> StateEstimate:
        """Take the measurements delivered in (last call, t_s]; return the estimate at t_s.

        u_applied: the command held over that interval (the thermal prediction); may be None
        only if no time has passed. x_true: required for ``truth`` (returned as is), ignored
        otherwise. Star-tracker measurements whose exposure lies beyond the gyro's time wait
        for the gyro; late ones (latency) are applied at their exposure time (Mekf).
        """
        t_s = float(t_s)
        if t_s < self.t_s - _EPS_S:
            raise InputError(f"AttitudeEstimator.update: t = {t_s!r} is before {self.t_s!r}")
        if self.type == "truth":
            if x_true is None:
                raise InputError("AttitudeEstimator(type='truth').update needs x_true")
            self.t_s = t_s
            self._estimate = self._truth_estimate(t_s, x_true)
            return self._estimate
        if u_applied is None and t_s > self.t_s + _EPS_S and self.thermal is not None:
            raise InputError("AttitudeEstimator.update: u_applied is needed once time advances")
        u = None if u_applied is None else np.asarray(u_applied, dtype=float).ravel()
        mekf = self.mekf
        w_sum, dt_sum = np.zeros(3), 0.0
        for m in sorted(measurements, key=lambda m: (m.t_s, _ORDER[type(m)])):
            if m.t_s > t_s + _EPS_S:
                raise InputError(
                    f"AttitudeEstimator.update: a measurement of t = {m.t_s!r} s at t = {t_s!r} s"
                )
            if isinstance(m, GyroMeasurement):
                t_start = m.t_s - m.dt_s
                if abs(t_start - mekf.t_s) > 1e-6:
                    raise InputError(
                        f"gyro interval starts at {t_start:.9g} s, the filter is at "
                        f"{mekf.t_s:.9g} s: the gyro stream must be contiguous"
                    )
                mekf.propagate(m.w_radps, m.dt_s)
                w_sum += m.w_radps * m.dt_s
                dt_sum += m.dt_s
                self._apply_pending()
            elif isinstance(m, StarTrackerMeasurement):
                self._pending.append(m)
                self._apply_pending()
            elif isinstance(m, ThermistorMeasurement):
                if self.thermal is not None:
                    self.thermal.predict(u, m.t_s - self.thermal.t_s)
                    self.thermal.update(m.T_K, self.sensors.thermistors.variance_K2)
            else:
                raise InputError(f"AttitudeEstimator.update: unknown measurement {m!r}")
        if self.rate is not None and u is not None:
            self.rate.predict(self._x_prev, u, t_s - self.t_s)
        self.last_gyro_mean = None
        if dt_sum > 0:
            w_gyro = w_sum / dt_sum - mekf.bias_radps
            R = self.sensors.gyro.arw_rad_per_sqrt_s**2 / dt_sum + mekf.sigma_bias_radps**2
            self.rate.update(w_gyro, R)
            self.last_gyro_mean = (w_gyro, np.asarray(R, dtype=float) * np.ones(3))
        self._w = self.rate.w.copy()
        if self.thermal is not None:
            self.thermal.predict(u, t_s - self.thermal.t_s)
        self.t_s = t_s
        q, _ = mekf.predict(t_s - mekf.t_s)
        x = self._pack(q, self._w)
        self._x_prev = x
        self._estimate = self._make_estimate(x)
        return self._estimate

    def _apply_pending(self) -> None:
        mekf = self.mekf
        keep = []
        for m in sorted(self._pending, key=lambda m: m.t_meas_s):
            if m.t_meas_s <= mekf.t_s + _EPS_S:
                mekf.update_star_tracker(m.q, m.t_meas_s, m.R_body_rad2)
            else:
                keep.append(m)
        self._pending = keep

    def _pack(self, q, w) -> np.ndarray:
        lay = self.layout
        if not lay.thermal:
            return lay.pack(q, w)
        if self.thermal is None:
            raise InputError("no thermal estimate")
        T = self.thermal.T_K
        m = lay.n_pairs
        return lay.pack(q, w, T[:m], T[m:])

    def _make_estimate(self, x: np.ndarray) -> StateEstimate:
        mekf = self.mekf
        return StateEstimate(
            t_s=self.t_s,
            x=np.array(x, dtype=float),
            P_attitude_rad2=mekf.P_attitude_rad2,
            sigma_attitude_rad=mekf.sigma_attitude_rad,
            bias_radps=mekf.bias_radps,
            sigma_bias_radps=mekf.sigma_bias_radps,
            sigma_T_K=None if self.thermal is None else self.thermal.sigma_K,
            estimator=self.type,
        )

    def _truth_estimate(self, t_s: float, x_true) -> StateEstimate:
        x = np.array(x_true, dtype=float)
        if x.shape != (self.model.nx,):
            raise InputError(f"x_true must have {self.model.nx} entries, got {x.shape}")
        return StateEstimate(
            t_s=t_s,
            x=x,
            P_attitude_rad2=np.zeros((3, 3)),
            sigma_attitude_rad=np.zeros(3),
            bias_radps=np.zeros(3),
            sigma_bias_radps=np.zeros(3),
            sigma_T_K=np.zeros(2 * self.layout.n_pairs) if self.layout.thermal else None,
            estimator="truth",
        )

    # -- latency compensation ----------------------------------------------------------------------
    def set_environment(self, params: ModelParams) -> None:
        """The model parameters of this moment of the orbit (the Sun, the nadir, the wind,
        the field as the flight software knows them): every filter predicts with them."""
        self.params = params
        vec = params.to_vector()
        for f in (self.rate, getattr(self, "thermal", None)):
            if f is not None:
                f._p = vec

    def predict_over_latency(self, dt_s: float, commands, x=None) -> np.ndarray:
        """The last estimate carried dt_s ahead on the model f (RK4), with commands applied.

        commands: one command u (held over dt_s) or an array (k, nu) applied in k equal
        pieces of dt_s / k (what the actuators will do while the controller computes).
        Uses the controller's params; quaternion renormalised. Returns the predicted x.
        x: the state to carry (default: the last estimate's).
        """
        if self._estimate is None:
            raise InputError("predict_over_latency before the first update")
        dt = float(dt_s)
        if dt < 0 or not np.isfinite(dt):
            raise InputError(f"predict_over_latency: dt_s must be >= 0, got {dt_s!r}")
        U = np.atleast_2d(np.asarray(commands, dtype=float))
        if U.shape[1] != self.model.nu:
            raise InputError(
                f"predict_over_latency: commands need {self.model.nu} channels, got {U.shape[1]}"
            )
        x = (self._estimate.x if x is None else np.asarray(x, dtype=float)).copy()
        if dt == 0:
            return x
        if self._rk4 is None:
            m = self.model
            self._rk4 = rk4_step(m.f, m.nx, m.nu, m.np, 1)
        p = self.params.to_vector()
        piece = dt / len(U)
        n_sub = max(1, int(np.ceil(piece / 0.5 - 1e-9)))  # RK4 steps of <= 0.5 s
        h = piece / n_sub
        for u in U:
            for _ in range(n_sub):
                x = np.asarray(self._rk4(x, u, p, h)[0]).ravel()
        return self.layout.normalised(x)


# -- reporting ------------------------------------------------------------------------------------
def knowledge_report(
    estimator: str,
    q_true,
    q_est,
    P_attitude_rad2=None,
    bias_true_radps=None,
    bias_est_radps=None,
) -> dict:
    """Report keys over the samples given (one row per sample; the caller picks the window).

    q_true, q_est (k, 4); P_attitude_rad2 (k, 3, 3); bias_true_radps, bias_est_radps (k, 3).
    knowledge error e_k = log(q_est* (x) q_true) (rad, body axes); knowledge_rms_arcsec =
    sqrt(mean e^2) per axis, knowledge_max_arcsec = max |e|; filter_sigma_arcsec = mean of
    sqrt(diag P) per axis; nees_mean = mean e' P^-1 e (3 if consistent); bias_error_rms_radps
    = sqrt(mean (b_est - b_true)^2) per axis. Without P (``truth``) filter_sigma is zeros and
    nees_mean None; without the biases bias_error_rms_radps is None.
    """
    qt = np.atleast_2d(np.asarray(q_true, dtype=float))
    qe = np.atleast_2d(np.asarray(q_est, dtype=float))
    if qt.shape != qe.shape or qt.shape[-1] != 4 or len(qt) == 0:
        raise InputError(f"knowledge_report: q_true {qt.shape} and q_est {qe.shape} must be (k, 4)")
    e = attitude_errors_rad(qe, qt)
    rms = np.sqrt(np.mean(e**2, axis=0)) / ARCSEC_RAD
    emax = float(np.max(np.linalg.norm(e, axis=1)) / ARCSEC_RAD)
    nees = None
    sig = [0.0, 0.0, 0.0]
    if P_attitude_rad2 is not None:
        P = np.asarray(P_attitude_rad2, dtype=float).reshape(-1, 3, 3)
        if len(P) != len(e):
            raise InputError("knowledge_report: one P per sample")
        d = np.sqrt(np.maximum(np.diagonal(P, axis1=1, axis2=2), 0.0))
        sig = (np.mean(d, axis=0) / ARCSEC_RAD).tolist()
        if np.all(d > 0):
            nees = float(
                np.mean([ei @ np.linalg.solve(Pi, ei) for ei, Pi in zip(e, P, strict=True)])
            )
    bias_rms = None
    if bias_true_radps is not None and bias_est_radps is not None:
        db = np.atleast_2d(np.asarray(bias_est_radps, float) - np.asarray(bias_true_radps, float))
        bias_rms = np.sqrt(np.mean(db**2, axis=0)).tolist()
    return {
        "estimator": str(estimator),
        "knowledge_rms_arcsec": rms.tolist(),
        "knowledge_max_arcsec": emax,
        "filter_sigma_arcsec": sig,
        "nees_mean": nees,
        "bias_error_rms_radps": bias_rms,
    }


class EstimationRecorder:
    """Collects (truth, estimate) per control step; ``report(window_s)`` -> knowledge_report."""

    def __init__(self, layout, estimator: str) -> None:
        self.layout, self.estimator = layout, estimator
        self.t_s: list[float] = []
        self.q_true: list[np.ndarray] = []
        self.q_est: list[np.ndarray] = []
        self.P_att: list[np.ndarray] = []
        self.bias_true: list[np.ndarray] = []
        self.bias_est: list[np.ndarray] = []

    def record(self, x_true, estimate: StateEstimate, bias_true_radps) -> None:
        """One sample: the true state, the estimate at the same time, the gyro's true bias."""
        lay = self.layout
        self.t_s.append(estimate.t_s)
        self.q_true.append(np.array(lay.quaternion(x_true), dtype=float))
        self.q_est.append(np.array(lay.quaternion(estimate.x), dtype=float))
        self.P_att.append(np.array(estimate.P_attitude_rad2, dtype=float))
        self.bias_true.append(np.array(bias_true_radps, dtype=float))
        self.bias_est.append(np.array(estimate.bias_radps, dtype=float))

    def report(self, window_s: tuple[float, float] | None = None) -> dict:
        """knowledge_report over the samples with t in window_s (closed), or all of them."""
        t = np.asarray(self.t_s)
        sel = np.ones(len(t), bool) if window_s is None else (t >= window_s[0]) & (t <= window_s[1])
        if not np.any(sel):
            raise InputError(f"EstimationRecorder.report: no samples in window {window_s!r}")
        truth = self.estimator == "truth"
        idx = np.flatnonzero(sel)
        return knowledge_report(
            self.estimator,
            np.asarray(self.q_true)[idx],
            np.asarray(self.q_est)[idx],
            None if truth else np.asarray(self.P_att)[idx],
            None if truth else np.asarray(self.bias_true)[idx],
            None if truth else np.asarray(self.bias_est)[idx],
        )
