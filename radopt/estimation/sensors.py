"""Sensor models (plant side): star tracker, rate gyro and vane thermistors, each seeded.

``SensorSuite(config, layout, seed)`` is fed the plant's true state once per control step
(``sample(t_s, x_true)``) and returns every measurement due since the previous call, in time
order. Between the true-state samples it has been given, the attitude is interpolated along
the geodesic (constant body rate, ``slerp``) and the temperatures linearly; feed it at the
resolution the truth needs (once per control step is exact for a constant rate over a step).

- Star tracker (exposed at t0 + k/rate, arrives latency_s later; none inside an outage):
  q_m = q(t_exp) (x) exp(n), n = s_c (I - b b') g + s_r b (b' g), g ~ N(0, I_3), so that
  cov(n) = s_c^2 (I - b b') + s_r^2 b b' (cross-boresight s_c, about boresight s_r).
- Gyro, rate-integrating, over [t_k, t_k+1] of length dt (Farrenkopf 1978; Crassidis &
  Junkins, Optimal Estimation of Dynamic Systems, 2nd ed., sec. 7.2):
  w_m = (1 + s) w_bar + (b_k + b_k+1)/2 + sqrt(sigma_v^2/dt + sigma_u^2 dt/12) N_v,
  b_k+1 = b_k + sigma_u sqrt(dt) N_u, where w_bar = log(q(t_k)* (x) q(t_k+1)) / dt is the
  true average rate (the constant rate that carries q(t_k) to q(t_k+1)); then rounded to the
  quantisation step if one is set. The dt/12 term is the variance of the mean of the bias's
  Brownian bridge over the interval, so that the angle increment error has exactly the
  variance sigma_v^2 dt + sigma_u^2 dt^3/3 the filter's Q assumes.
- Thermistors, one per vane, instantaneous at t0 + k/rate: T_m = T + sigma_K N, rounded to
  quantisation_K if set; in the layout's order [T_a (n), T_b (n)].

Each sensor draws from its own numpy Generator, a child of one SeedSequence (spawned in the
order star tracker, gyro, thermistors), so changing one sensor's settings leaves the other
streams untouched.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from radopt.dynamics.layout import StateLayout
from radopt.errors import InputError
from radopt.estimation.config import (
    FineGuidanceConfig,
    GyroConfig,
    SensorConfig,
    StarTrackerConfig,
    ThermistorConfig,
)
from radopt.estimation.rotation import qconj, qmul, qnormalise, quat_exp, quat_log

_EPS_S = 1e-9  # time tolerance for "due" comparisons, s

__all__ = [
    "Gyro",
    "GyroMeasurement",
    "Measurement",
    "SensorSuite",
    "StarTracker",
    "StarTrackerMeasurement",
    "ThermistorMeasurement",
    "Thermistors",
    "TruthHistory",
    "make_rngs",
]


@dataclass(frozen=True)
class StarTrackerMeasurement:
    """Attitude quaternion q (body -> inertial) exposed at t_meas_s, delivered at t_s (s).

    R_body_rad2: its covariance in body axes (None: the star tracker's configured one);
    source: "star_tracker" or "fine_guidance" (a two-axis line of sight, no roll).
    """

    t_s: float
    t_meas_s: float
    q: np.ndarray
    R_body_rad2: np.ndarray | None = None
    source: str = "star_tracker"


@dataclass(frozen=True)
class GyroMeasurement:
    """Average body rate w_radps (rad/s) over [t_s - dt_s, t_s], delivered at t_s."""

    t_s: float
    dt_s: float
    w_radps: np.ndarray


@dataclass(frozen=True)
class ThermistorMeasurement:
    """Vane temperatures T_K (K) at t_s, layout order [T_a (n), T_b (n)]."""

    t_s: float
    T_K: np.ndarray


Measurement = StarTrackerMeasurement | GyroMeasurement | ThermistorMeasurement
_ORDER = {GyroMeasurement: 0, StarTrackerMeasurement: 1, ThermistorMeasurement: 2}


def make_rngs(seed: int | np.random.SeedSequence | None, n: int = 3) -> list[np.random.Generator]:
    """n independent Generators from children of SeedSequence(seed) (seed may already be one)."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.default_rng(c) for c in ss.spawn(n)]


class TruthHistory:
    """True-state samples (t, x), interpolated: attitude by slerp, everything else linearly."""

    def __init__(self, layout: StateLayout, keep_s: float) -> None:
        self.layout = layout
        self.keep_s = float(keep_s)
        self._t: deque[float] = deque()
        self._x: deque[np.ndarray] = deque()
        self._q: deque[np.ndarray] = deque()  # unit quaternion of each sample
        self._phi: deque[np.ndarray] = deque()  # log(q_i* (x) q_i+1): the step to the next

    @property
    def t_first_s(self) -> float:
        """Time of the oldest sample kept, s."""
        return self._t[0]

    @property
    def t_last_s(self) -> float:
        """Time of the newest sample, s."""
        return self._t[-1]

    def __len__(self) -> int:
        return len(self._t)

    def append(self, t_s: float, x: np.ndarray) -> None:
        """Add a sample (times strictly increasing) and forget those older than keep_s."""
        if self._t and not t_s > self._t[-1]:
            raise InputError(
                f"SensorSuite.sample: times must increase, got t = {t_s!r} after {self._t[-1]!r}"
            )
        x = np.array(x, dtype=float)
        if x.shape != (self.layout.nx,) or not np.all(np.isfinite(x)):
            raise InputError(
                f"SensorSuite.sample: x_true must be {self.layout.nx} finite numbers, "
                f"got shape {x.shape}"
            )
        q = qnormalise(np.asarray(self.layout.quaternion(x), dtype=float))
        if self._q:
            self._phi.append(quat_log(qmul(qconj(self._q[-1]), q)))
        self._t.append(float(t_s))
        self._x.append(x)
        self._q.append(q)
        while len(self._t) > 2 and self._t[1] < t_s - self.keep_s:
            self._t.popleft()
            self._x.popleft()
            self._q.popleft()
            self._phi.popleft()

    def _bracket(self, t_s: float) -> tuple[int, float]:
        if not self._t or t_s < self._t[0] - _EPS_S or t_s > self._t[-1] + _EPS_S:
            raise InputError(f"true state at t = {t_s!r} is outside the samples kept")
        # the samples are few (keep_s): a linear scan from the end is fastest
        i = len(self._t) - 1
        while i > 0 and self._t[i - 1] >= t_s:
            i -= 1
        if i == 0:
            return 0, 0.0
        t0, t1 = self._t[i - 1], self._t[i]
        return i - 1, min(max((t_s - t0) / (t1 - t0), 0.0), 1.0)

    def quaternion(self, t_s: float) -> np.ndarray:
        """True attitude at t_s (geodesic between the bracketing samples)."""
        i, f = self._bracket(t_s)
        if f >= 1.0 - 1e-12:
            return self._q[i + 1].copy()
        if f <= 1e-12:
            return self._q[i].copy()
        return qnormalise(qmul(self._q[i], quat_exp(f * self._phi[i])))  # slerp

    def rate_radps(self, t_s: float) -> np.ndarray:
        """True body rate at t_s (linear between samples), rad/s."""
        i, f = self._bracket(t_s)
        lay = self.layout
        xa = self._x[i]
        xb = self._x[i + 1] if f > 0.0 else xa
        return (1 - f) * lay.rate_radps(xa) + f * lay.rate_radps(xb)

    def temperatures_K(self, t_s: float) -> np.ndarray:
        """True vane temperatures [T_a, T_b] at t_s (linear between samples), K."""
        i, f = self._bracket(t_s)
        lay = self.layout
        xa = self._x[i]
        xb = self._x[i + 1] if f > 0.0 else xa
        Ta = (1 - f) * lay.T_a_K(xa) + f * lay.T_a_K(xb)
        Tb = (1 - f) * lay.T_b_K(xa) + f * lay.T_b_K(xb)
        return np.concatenate([Ta, Tb])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(q) v for one unit quaternion (body -> inertial)."""
    return qmul(qmul(q, np.concatenate([[0.0], v])), qconj(q))[1:]


class StarTracker:
    """Star-tracker model (see the module docstring); `due(t, truth)` yields measurements.

    No solution is delivered for an exposure inside an outage, at a body rate beyond the
    tracking limits (config.too_fast) or with the Sun within the exclusion angle of the
    boresight (sun_I: the Sun's inertial direction, or a function of time giving it, None
    behind the Earth; None: no Sun); each is counted.
    """

    def __init__(
        self,
        config: StarTrackerConfig,
        rng: np.random.Generator,
        t0_s: float,
        sun_I=None,
        faults=None,
    ) -> None:
        self.config, self.rng, self.t0_s = config, rng, float(t0_s)
        self.faults = faults  # radopt.fdir.PlantFaults: injected outages (plant truth)
        b = config.boresight
        self._P_cross = np.eye(3) - np.outer(b, b)
        self._b = b
        self._k = 0
        self.n_skipped_outage = 0
        self.n_skipped_rate = 0
        self.n_skipped_sun = 0
        # the Sun's direction: fixed, or (in orbit) a function of time
        self._sun_at = sun_I if callable(sun_I) else None
        fixed = None if sun_I is None or callable(sun_I) else np.asarray(sun_I, float)
        self._sun = None if fixed is None else fixed / np.linalg.norm(fixed)
        self._limited = config.max_rate_cross_radps > 0 or config.max_rate_roll_radps > 0

    def noise_rad(self) -> np.ndarray:
        """One draw of the body-frame noise rotation n (rad), cov = s_c^2 (I - bb') + s_r^2 bb'."""
        g = self.rng.normal(size=3)
        c = self.config
        return c.sigma_cross_rad * (self._P_cross @ g) + c.sigma_roll_rad * self._b * (self._b @ g)

    def due(self, t_s: float, truth: TruthHistory) -> list[StarTrackerMeasurement]:
        """Measurements arriving in (last call, t_s]."""
        c, out = self.config, []
        while True:
            t_exp = self.t0_s + self._k * c.period_s
            if t_exp + c.latency_s > t_s + _EPS_S:
                return out
            self._k += 1
            n = self.noise_rad()  # drawn for every exposure, so outages do not shift the stream
            if c.in_outage(t_exp) or (self.faults and self.faults.star_tracker_out(t_exp)):
                self.n_skipped_outage += 1
                continue
            if self._limited and c.too_fast(truth.rate_radps(t_exp)):
                self.n_skipped_rate += 1
                continue
            q_true = truth.quaternion(t_exp)
            sun = self._sun if self._sun_at is None else self._sun_at(t_exp)
            if sun is not None and c.sun_exclusion_rad > 0:
                cos_sun = float(_rotate(q_true, self._b) @ sun)
                if cos_sun > np.cos(c.sun_exclusion_rad):
                    self.n_skipped_sun += 1
                    continue
            q = qmul(q_true, quat_exp(n))
            out.append(StarTrackerMeasurement(t_exp + c.latency_s, t_exp, qnormalise(q)))


class FineGuidance:
    """Fine guidance sensor: the payload's two-axis line of sight (FineGuidanceConfig).

    q_m = q(t_exp) (x) exp(n), n = sigma (I - b b') g: noise only across the boresight b; the
    filter is given R = sigma^2 (I - b b') + (1 rad)^2 b b' (nothing learned about b). It
    sees its target only while the true boresight is within the field of view of the
    target's direction, R(q_target) b, with q_target = target(t) (None: no target, e.g. a
    spin); lost exposures are counted (n_lost).
    """

    def __init__(self, config: FineGuidanceConfig, rng, t0_s: float, target=None) -> None:
        self.config, self.rng, self.t0_s = config, rng, float(t0_s)
        self.target = target
        b = config.boresight
        self._b, self._P_cross = b, np.eye(3) - np.outer(b, b)
        self._R = config.covariance_body_rad2()
        self._cos_fov = float(np.cos(config.fov_half_angle_rad))
        self._k = 0
        self.n_lost = 0

    def due(self, t_s: float, truth: TruthHistory) -> list[StarTrackerMeasurement]:
        """Line-of-sight measurements arriving in (last call, t_s]."""
        c, out = self.config, []
        while True:
            t_exp = self.t0_s + self._k * c.period_s
            if t_exp + c.latency_s > t_s + _EPS_S:
                return out
            self._k += 1
            n = c.sigma_rad * (self._P_cross @ self.rng.normal(size=3))
            q_t = None if self.target is None else self.target(t_exp)
            q_true = truth.quaternion(t_exp)
            if (
                q_t is None
                or float(_rotate(q_true, self._b) @ _rotate(np.asarray(q_t, float), self._b))
                < self._cos_fov
            ):
                self.n_lost += 1
                continue
            q = qnormalise(qmul(q_true, quat_exp(n)))
            out.append(
                StarTrackerMeasurement(t_exp + c.latency_s, t_exp, q, self._R, "fine_guidance")
            )


class Gyro:
    """Rate-integrating gyro (Farrenkopf model, module docstring); keeps its true bias."""

    def __init__(
        self, config: GyroConfig, rng: np.random.Generator, t0_s: float, faults=None
    ) -> None:
        self.config, self.rng, self.t0_s = config, rng, float(t0_s)
        self.bias_radps = np.array(config.bias_initial_radps, dtype=float)
        self.faults = faults  # radopt.fdir.PlantFaults: bias steps (plant truth)
        self._step_radps = np.zeros(3)  # the steps already in bias_radps
        self._scale = 1.0 + np.array(config.scale_factor_error)
        self._k = 1
        self._q_last: np.ndarray | None = None  # true attitude at the end of the last interval

    def measure(self, q_start: np.ndarray, q_end: np.ndarray, dt_s: float) -> np.ndarray:
        """Measured average rate over an interval from the true attitudes at its ends, rad/s."""
        c = self.config
        w_bar = quat_log(qmul(qconj(q_start), q_end)) / dt_s
        sv, su = c.arw_rad_per_sqrt_s, c.rrw_rad_per_s_sqrt_s
        b_next = self.bias_radps + su * np.sqrt(dt_s) * self.rng.normal(size=3)
        sigma = np.sqrt(sv * sv / dt_s + su * su * dt_s / 12.0)
        w = self._scale * w_bar + 0.5 * (self.bias_radps + b_next) + sigma * self.rng.normal(size=3)
        self.bias_radps = b_next
        if c.quantisation_radps > 0:
            w = c.quantisation_radps * np.round(w / c.quantisation_radps)
        return w

    def due(self, t_s: float, truth: TruthHistory) -> list[GyroMeasurement]:
        """Measurements whose interval ends in (last call, t_s]."""
        c, out = self.config, []
        while True:
            t_end = self.t0_s + self._k * c.period_s
            if t_end > t_s + _EPS_S:
                return out
            t_start = self.t0_s + (self._k - 1) * c.period_s
            self._k += 1
            dt = t_end - t_start
            if self.faults:  # a bias step at or before the interval's start
                step = self.faults.gyro_bias_step_radps(t_start)
                self.bias_radps = self.bias_radps + (step - self._step_radps)
                self._step_radps = step
            q_start = self._q_last if self._q_last is not None else truth.quaternion(t_start)
            self._q_last = truth.quaternion(t_end)
            w = self.measure(q_start, self._q_last, dt)
            out.append(GyroMeasurement(t_end, dt, w))


class Thermistors:
    """One thermistor per vane: T + sigma_K N, optionally quantised; faults (a
    radopt.fdir.PlantFaults) change what a failed one reads."""

    def __init__(
        self, config: ThermistorConfig, rng: np.random.Generator, t0_s: float, faults=None
    ) -> None:
        self.config, self.rng, self.t0_s = config, rng, float(t0_s)
        self.faults = faults
        self._k = 0

    def due(self, t_s: float, truth: TruthHistory) -> list[ThermistorMeasurement]:
        """Readings taken in (last call, t_s]."""
        c, out = self.config, []
        while True:
            t = self.t0_s + self._k * c.period_s
            if t > t_s + _EPS_S:
                return out
            self._k += 1
            T = truth.temperatures_K(t)
            T = T + c.sigma_K * self.rng.normal(size=T.size)
            if self.faults:
                T = self.faults.thermistor_readings_K(t, T)
            if c.quantisation_K > 0:
                T = c.quantisation_K * np.round(T / c.quantisation_K)
            out.append(ThermistorMeasurement(t, T))


class SensorSuite:
    """All sensors of the spacecraft; ``sample(t_s, x_true)`` once per control step.

    config: the sensors' true behaviour; layout: the model's StateLayout (thermistors only
    for the thermal layout); seed: int or SeedSequence (children: star tracker, gyro,
    thermistors, fine guidance: a new sensor leaves the others' streams as they were). The
    first call of sample fixes t0 (its time) for all schedules. sun_I: the Sun's inertial
    direction (star-tracker exclusion); target: t -> the attitude whose boresight the fine
    guidance sensor's target lies along (None: no target); faults: the plant's
    radopt.fdir.PlantFaults (thermistor, star-tracker and gyro faults), None: healthy.
    """

    def __init__(
        self,
        config: SensorConfig,
        layout: StateLayout,
        seed: int | np.random.SeedSequence | None = 0,
        *,
        sun_I=None,
        target=None,
        faults=None,
    ) -> None:
        self.config, self.layout = config, layout
        self._rngs = make_rngs(seed, 4)
        self._sun_I, self._target = sun_I, target
        self.faults = faults  # radopt.fdir.PlantFaults (plant truth) or None
        st, gy, fg = config.star_tracker, config.gyro, config.fine_guidance
        keep = st.latency_s + st.period_s + gy.period_s + config.thermistors.period_s + 1.0
        keep = max(keep, fg.latency_s + fg.period_s + gy.period_s + 1.0)
        self.truth = TruthHistory(layout, keep)
        self.star_tracker: StarTracker | None = None
        self.gyro: Gyro | None = None
        self.thermistors: Thermistors | None = None
        self.fine_guidance: FineGuidance | None = None

    @property
    def gyro_bias_radps(self) -> np.ndarray:
        """The gyro's true bias now (for reporting the bias-estimate error), rad/s."""
        if self.gyro is None:
            return np.array(self.config.gyro.bias_initial_radps)
        return self.gyro.bias_radps.copy()

    def _start(self, t0_s: float) -> None:
        c, r = self.config, self._rngs
        fl = self.faults
        self.star_tracker = StarTracker(c.star_tracker, r[0], t0_s, self._sun_I, fl)
        self.gyro = Gyro(c.gyro, r[1], t0_s, fl)
        if self.layout.thermal:
            self.thermistors = Thermistors(c.thermistors, r[2], t0_s, fl)
        if c.fine_guidance.enabled:
            self.fine_guidance = FineGuidance(c.fine_guidance, r[3], t0_s, self._target)

    def sample(self, t_s: float, x_true: np.ndarray) -> list[Measurement]:
        """Record the true state at t_s; return the measurements due in (last call, t_s].

        Sorted by delivery time, gyro before star tracker before thermistors at equal times
        (so a filter propagates to t before it updates at t).
        """
        t_s = float(t_s)
        self.truth.append(t_s, x_true)
        if self.star_tracker is None:
            self._start(t_s)
        out: list[Measurement] = []
        out += self.gyro.due(t_s, self.truth)
        out += self.star_tracker.due(t_s, self.truth)
        if self.fine_guidance is not None:
            out += self.fine_guidance.due(t_s, self.truth)
        if self.thermistors is not None:
            out += self.thermistors.due(t_s, self.truth)
        out.sort(key=lambda m: (m.t_s, _ORDER[type(m)]))
        return out
