"""Multiplicative extended Kalman filter (MEKF): attitude from a star tracker and a rate gyro.

Error state dx = [dtheta (3, rad, body frame), dbeta (3, rad/s)] with
q_true = q_est (x) exp(dtheta) and beta_true = beta_est + dbeta (Lefferts, Markley & Shuster
1982; Markley & Crassidis, Fundamentals of Spacecraft Attitude Determination and Control,
2014, ch. 6; Crassidis & Junkins, Optimal Estimation of Dynamic Systems, 2nd ed., sec. 7.2).

Propagation over a gyro interval dt with the bias-corrected rate w = w_m - beta_est, held
constant (a rate-integrating gyro's angle increment):
  q+ = q (x) exp(w dt)                                        (exact rotation)
  P+ = Phi P Phi' + Q,  Phi = [[Phi11, Phi12], [0, I]],
  Phi11 = exp(-[w x] dt) = I - sin(a)/|w| [w x] + (1 - cos a)/|w|^2 [w x]^2,   a = |w| dt
  Phi12 = -(I dt - (1 - cos a)/|w|^2 [w x] + (a - sin a)/|w|^3 [w x]^2)
  Q = [[(s_v^2 dt + s_u^2 dt^3/3 + d^2 dt^2/12) I, -(s_u^2 dt^2/2) I],
       [-(s_u^2 dt^2/2) I,                           (s_u^2 dt) I]]
(Farrenkopf's gyro model: s_v the ARW, s_u the bias random walk, d the output quantisation
step; exact for w = 0 and for the isotropic s_v term at any w).

Star-tracker update with the measured quaternion q_m and its body-frame covariance R:
  z = log(q_est* (x) q_m) (rotation vector, rad), H = [I 0], S = H P H' + R, K = P H' S^-1,
  dx = K z, P = (I - K H) P (I - K H)' + K R K' (Joseph form), then P = (P + P')/2.
Reset: q_est = q_est (x) exp(dx_theta) (renormalised), beta_est += dx_beta, dx = 0 (the
first-order reset leaves P unchanged).

Latency: a measurement exposed at t_meas < t (the filter's time) is applied where it belongs:
the filter keeps the events (gyro intervals, star-tracker updates) of the last history_s
seconds with its state before each, goes back to the state at t_meas (splitting the gyro
interval that contains t_meas, same rate on both parts), applies the update there and
replays the later events. The result is exactly what a filter that had received the
measurement on time would hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radopt.dynamics.quaternion import check_unit_quaternion
from radopt.errors import InputError
from radopt.estimation.config import GyroConfig, SensorConfig
from radopt.estimation.rotation import (
    qconj,
    qmul,
    qnormalise,
    quat_exp,
    quat_log,
    skew,
)
from radopt.units import ARCSEC_RAD

__all__ = [
    "Mekf",
    "StarTrackerUpdate",
    "initial_covariance",
    "process_noise",
    "transition_matrix",
]

_EPS_S = 1e-9
_EYE6 = np.eye(6)
R_FLOOR_RAD = 1e-3 * ARCSEC_RAD
"""Smallest star-tracker 1-sigma the filter uses (keeps R positive definite), rad."""


def initial_covariance(sigma_attitude_rad: float, sigma_bias_radps: float) -> np.ndarray:
    """P0 = diag(s_att^2 I_3, s_bias^2 I_3) (rad^2, (rad/s)^2)."""
    return np.diag([sigma_attitude_rad**2] * 3 + [sigma_bias_radps**2] * 3)


def transition_matrix(w_radps: np.ndarray, dt_s: float) -> np.ndarray:
    """Error-state transition Phi (6x6) over dt at the constant rate w (module docstring)."""
    w = np.asarray(w_radps, dtype=float)
    W = skew(w)
    W2 = W @ W
    n = float(np.linalg.norm(w))
    a = n * dt_s
    if a < 1e-3:
        # series to O(a^2) relative: sin a/n = dt (1 - a^2/6),
        # (1 - cos a)/n^2 = dt^2/2 (1 - a^2/12), (a - sin a)/n^3 = dt^3/6 (1 - a^2/20)
        s1 = dt_s * (1 - a * a / 6)
        c1 = dt_s * dt_s / 2 * (1 - a * a / 12)
        c2 = dt_s**3 / 6 * (1 - a * a / 20)
    else:
        s1 = np.sin(a) / n
        c1 = (1 - np.cos(a)) / n**2
        c2 = (a - np.sin(a)) / n**3
    Phi = _EYE6.copy()
    Phi[:3, :3] += c1 * W2 - s1 * W
    Phi[:3, 3:] = c1 * W - c2 * W2
    Phi[0, 3] -= dt_s
    Phi[1, 4] -= dt_s
    Phi[2, 5] -= dt_s
    return Phi


def process_noise(gyro: GyroConfig, dt_s: float) -> np.ndarray:
    """Discrete Q (6x6) of Farrenkopf's gyro model over dt (module docstring)."""
    sv, su, d = gyro.arw_rad_per_sqrt_s, gyro.rrw_rad_per_s_sqrt_s, gyro.quantisation_radps
    q11 = sv * sv * dt_s + su * su * dt_s**3 / 3 + d * d * dt_s * dt_s / 12
    q12 = -su * su * dt_s * dt_s / 2
    q22 = su * su * dt_s
    Q = np.zeros((6, 6))
    i3 = np.eye(3)
    Q[:3, :3] = q11 * i3
    Q[:3, 3:] = q12 * i3
    Q[3:, :3] = q12 * i3
    Q[3:, 3:] = q22 * i3
    return Q


@dataclass(frozen=True)
class StarTrackerUpdate:
    """Outcome of one star-tracker update: residual z (rad), NIS z' S^-1 z, events replayed."""

    t_meas_s: float
    residual_rad: np.ndarray
    nis: float
    replayed: int


class _Event:
    """A gyro interval [t_start, t_start + dt] or a star-tracker update at t_start."""

    __slots__ = ("t_start", "dt", "kind", "data", "R", "snap")

    def __init__(self, t_start, dt, kind, data, R=None, snap=None) -> None:
        self.t_start, self.dt, self.kind, self.data, self.R, self.snap = (
            t_start,
            dt,
            kind,
            data,
            R,
            snap,
        )

    @property
    def t_end(self) -> float:
        return self.t_start + self.dt


class Mekf:
    """MEKF on gyro + star tracker (module docstring for the equations).

    sensors: the filter's model of the sensors (gyro noise for Q; star-tracker sigmas and
    boresight for the default R; its latency sets how long a history is kept); q0 (4),
    bias0_radps (3), P0 (6x6) the initial estimate; t0_s the filter's initial time;
    rate0_radps the rate `predict` uses before the first gyro measurement.
    Call ``propagate`` for every gyro measurement in time order and
    ``update_star_tracker`` for every star-tracker measurement once the gyro has reached
    its exposure time.
    """

    def __init__(
        self,
        sensors: SensorConfig,
        q0,
        bias0_radps=(0.0, 0.0, 0.0),
        P0: np.ndarray | None = None,
        *,
        t0_s: float = 0.0,
        history_s: float | None = None,
        rate0_radps=(0.0, 0.0, 0.0),
    ) -> None:
        self.sensors = sensors
        self._q = check_unit_quaternion("Mekf q0", q0)
        b = np.asarray(bias0_radps, dtype=float)
        if b.shape != (3,) or not np.all(np.isfinite(b)):
            raise InputError(f"Mekf bias0_radps must be 3 finite numbers, got {bias0_radps!r}")
        self._b = b.copy()
        if P0 is None:
            P0 = initial_covariance(60 * ARCSEC_RAD, 1e-5)
        P0 = np.array(P0, dtype=float)
        if P0.shape != (6, 6) or not np.all(np.isfinite(P0)):
            raise InputError(f"Mekf P0 must be a finite 6x6 matrix, got shape {P0.shape}")
        P0 = 0.5 * (P0 + P0.T)
        if np.linalg.eigvalsh(P0).min() <= 0:
            raise InputError("Mekf P0 must be positive definite")
        self._P = P0
        self._w_hat = np.array(rate0_radps, dtype=float).reshape(3)
        self.t_s = float(t0_s)
        st, gy = sensors.star_tracker, sensors.gyro
        self.history_s = (
            float(history_s)
            if history_s is not None
            else max(
                st.latency_s,
                sensors.fine_guidance.latency_s if sensors.fine_guidance.enabled else 0.0,
            )
            + 2 * gy.period_s
            + st.period_s
            + 0.5
        )
        self._R_default = st.covariance_body_rad2(floor_rad=R_FLOOR_RAD)
        self._Q_cache: dict[float, np.ndarray] = {}
        self._events: list[_Event] = []
        self.n_updates = 0
        self.n_dropped_late = 0
        self.last_update: StarTrackerUpdate | None = None

    # -- state ------------------------------------------------------------------------------
    @property
    def attitude(self) -> np.ndarray:
        """Estimated attitude quaternion (body -> inertial, scalar first), copy."""
        return self._q.copy()

    @property
    def bias_radps(self) -> np.ndarray:
        """Estimated gyro bias, rad/s, copy."""
        return self._b.copy()

    @property
    def rate_radps(self) -> np.ndarray:
        """Last bias-corrected gyro rate w_m - beta_est used in propagation, rad/s."""
        return self._w_hat.copy()

    @property
    def P(self) -> np.ndarray:
        """Error-state covariance (6x6): [dtheta (rad), dbeta (rad/s)], copy."""
        return self._P.copy()

    @property
    def P_attitude_rad2(self) -> np.ndarray:
        """Attitude block of P (3x3), rad^2."""
        return self._P[:3, :3].copy()

    @property
    def sigma_attitude_rad(self) -> np.ndarray:
        """1-sigma of the attitude error about each body axis, rad."""
        return np.sqrt(np.diag(self._P)[:3])

    @property
    def sigma_bias_radps(self) -> np.ndarray:
        """1-sigma of the bias error per axis, rad/s."""
        return np.sqrt(np.diag(self._P)[3:])

    def _snapshot(self):
        return (self._q.copy(), self._b.copy(), self._P.copy(), self._w_hat.copy())

    def _restore(self, snap) -> None:
        q, b, P, w = snap
        self._q, self._b, self._P, self._w_hat = q.copy(), b.copy(), P.copy(), w.copy()

    def _Q(self, dt_s: float) -> np.ndarray:
        key = round(dt_s, 12)
        Q = self._Q_cache.get(key)
        if Q is None:
            if len(self._Q_cache) > 64:
                self._Q_cache.clear()
            Q = self._Q_cache[key] = process_noise(self.sensors.gyro, dt_s)
        return Q

    # -- core steps ---------------------------------------------------------------------------
    def _propagate_core(self, w_meas: np.ndarray, dt_s: float) -> None:
        w = w_meas - self._b
        q = qmul(self._q, quat_exp(w * dt_s))
        self._q = qnormalise(q)
        Phi = transition_matrix(w, dt_s)
        P = Phi @ self._P @ Phi.T + self._Q(dt_s)
        self._P = 0.5 * (P + P.T)
        self._w_hat = w

    def _update_core(self, q_meas: np.ndarray, R: np.ndarray, t_meas: float) -> StarTrackerUpdate:
        z = quat_log(qmul(qconj(self._q), q_meas))
        P = self._P
        S = P[:3, :3] + R
        S = 0.5 * (S + S.T)
        K = np.linalg.solve(S, P[:3, :]).T  # P H' S^-1 (S symmetric), 6x3
        dx = K @ z
        IKH = _EYE6.copy()
        IKH[:, :3] -= K
        P = IKH @ P @ IKH.T + K @ R @ K.T
        self._P = 0.5 * (P + P.T)
        q = qmul(self._q, quat_exp(dx[:3]))
        self._q = qnormalise(q)
        self._b = self._b + dx[3:]
        nis = float(z @ np.linalg.solve(S, z))
        return StarTrackerUpdate(t_meas, z, nis, 0)

    def _apply(self, ev: _Event) -> StarTrackerUpdate | None:
        ev.snap = self._snapshot()
        if ev.kind == "gyro":
            self._propagate_core(ev.data, ev.dt)
            self.t_s = ev.t_end
            return None
        self.t_s = ev.t_start
        return self._update_core(ev.data, ev.R, ev.t_start)

    def _prune(self) -> None:
        ev = self._events
        cut = self.t_s - self.history_s
        n = 0
        while n < len(ev) - 1 and ev[n].t_end < cut:
            n += 1
        if n:
            del ev[:n]

    # -- public steps -------------------------------------------------------------------------
    def propagate(self, w_meas_radps, dt_s: float) -> None:
        """Advance by one gyro interval dt_s with the measured average rate (rad/s)."""
        w = np.asarray(w_meas_radps, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise InputError(f"Mekf.propagate: w_meas_radps must be 3 finite numbers, got {w!r}")
        dt = float(dt_s)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"Mekf.propagate: dt_s must be > 0, got {dt_s!r}")
        ev = _Event(self.t_s, dt, "gyro", w.copy())
        self._events.append(ev)
        self._apply(ev)
        self._prune()

    def update_star_tracker(
        self, q_meas, t_meas_s: float | None = None, R_body_rad2: np.ndarray | None = None
    ) -> StarTrackerUpdate | None:
        """Star-tracker update with q_meas exposed at t_meas_s (default: now).

        R_body_rad2 (3x3, rad^2) defaults to the configured sensor's covariance in body axes.
        t_meas_s may lie in the past (latency): the update is applied at t_meas_s and the
        later gyro intervals are replayed; a measurement older than the history kept is
        dropped (counted in n_dropped_late, returns None). t_meas_s later than the filter's
        time is an error: propagate the gyro to the exposure time first.
        """
        q_m = check_unit_quaternion("star-tracker quaternion", q_meas)
        t_m = self.t_s if t_meas_s is None else float(t_meas_s)
        if t_m > self.t_s + _EPS_S:
            raise InputError(
                f"Mekf.update_star_tracker: exposure t = {t_m:.9g} s is after the filter time "
                f"{self.t_s:.9g} s; propagate the gyro to it first"
            )
        R = self._R_default if R_body_rad2 is None else np.asarray(R_body_rad2, dtype=float)
        if R.shape != (3, 3):
            raise InputError(f"Mekf.update_star_tracker: R must be 3x3, got shape {R.shape}")
        st = _Event(t_m, 0.0, "st", q_m, R)
        if t_m >= self.t_s - _EPS_S:
            st.t_start = self.t_s
            self._events.append(st)
            info = self._apply(st)
        else:
            info = self._insert_late(st)
        if info is not None:
            self.n_updates += 1
            self.last_update = info
        return info

    def _insert_late(self, st: _Event) -> StarTrackerUpdate | None:
        evs, t_m = self._events, st.t_start
        i = 0
        while i < len(evs) and evs[i].t_end <= t_m + _EPS_S:
            i += 1
        if i == len(evs) or evs[i].t_start > t_m + _EPS_S:
            self.n_dropped_late += 1
            return None
        e = evs[i]
        if e.kind == "gyro" and e.t_start < t_m - _EPS_S:
            first = _Event(e.t_start, t_m - e.t_start, "gyro", e.data)
            second = _Event(t_m, e.t_end - t_m, "gyro", e.data)
            tail = [first, st, second, *evs[i + 1 :]]
        else:
            st.t_start = e.t_start  # within _EPS_S of t_m
            tail = [st, *evs[i:]]
        self._restore(e.snap)
        self.t_s = tail[0].t_start
        info = None
        for ev in tail:
            out = self._apply(ev)
            if ev is st:
                info = out
        self._events = evs[:i] + tail
        self._prune()
        return StarTrackerUpdate(info.t_meas_s, info.residual_rad, info.nis, len(tail) - 1)

    def predict(self, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(q, w) dt_s ahead with the last bias-corrected rate held: q (x) exp(w dt); no update."""
        q = qmul(self._q, quat_exp(self._w_hat * float(dt_s)))
        return qnormalise(q), self._w_hat.copy()
