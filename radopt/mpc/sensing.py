"""Measurement side of the closed loop: what the controller is shown of the plant's state.

Two kinds behind one call, ``observe(t_s, x_true, u_applied) -> x`` (a full state in the
model's layout, which the controller flies on):

- ``EstimatedSensing`` (estimator ``mekf``, the default): the plant's sensors
  (radopt.estimation.SensorSuite: star tracker, gyro, thermistors) feed the estimator
  (radopt.estimation.AttitudeEstimator: MEKF + thermal EKF); with a command latency L the
  estimate is carried L ahead on the model with the command already sent, so the controller
  acts on the state at the time its command takes effect. The truth is kept only for scoring
  (``recorder``: knowledge error, filter sigma, NEES).
- ``Sensing`` (estimator ``truth``): the true state ``delay_steps`` control intervals ago,
  with optional white noise on the attitude (small rotation of random axis, angle
  ~ N(0, sigma) arcsec) and on the body rate (N(0, sigma) rad/s per axis); vane temperatures
  exact. Its own seeded random stream.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from radopt.dynamics.layout import StateLayout
from radopt.dynamics.quaternion import body_to_inertial, quat_from_axis_angle, quat_multiply
from radopt.estimation import AttitudeEstimator, EstimationRecorder, SensorSuite
from radopt.estimation.control_filter import ControlFilter, ControlFilterConfig
from radopt.estimation.rotation import quat_exp
from radopt.estimation.sensors import StarTrackerMeasurement, ThermistorMeasurement
from radopt.fdir.monitor import FaultMonitor
from radopt.units import ARCSEC_RAD


class Sensing:
    """Delayed, noisy view of the true state (estimator ``truth``)."""

    def __init__(
        self,
        layout: StateLayout,
        *,
        delay_steps: int = 0,
        noise_attitude_arcsec: float = 0.0,
        noise_rate_radps: float = 0.0,
        seed: int | None = 0,
    ) -> None:
        self.layout = layout
        self.delay_steps = int(delay_steps)
        self.noise_attitude_arcsec = float(noise_attitude_arcsec)
        self.noise_rate_radps = float(noise_rate_radps)
        self.rng = np.random.default_rng(seed)
        self._history: deque[np.ndarray] = deque(maxlen=self.delay_steps + 1)
        self.recorder = None

    def record(self, x_true: np.ndarray) -> None:
        """Take the plant's true state at the current sample."""
        self._history.append(np.array(x_true, dtype=float))

    def measure(self) -> np.ndarray:
        """The measurement at the current sample (the oldest state kept, plus noise)."""
        if not self._history:
            raise RuntimeError("Sensing.measure() before any record(x)")
        lay = self.layout
        meas = self._history[0].copy()  # len <= delay+1: the state delay_steps samples ago
        if self.noise_attitude_arcsec > 0:
            dq = quat_from_axis_angle(
                self.rng.normal(size=3), self.rng.normal() * self.noise_attitude_arcsec * ARCSEC_RAD
            )
            meas = lay.with_attitude(meas, quat_multiply(lay.quaternion(meas), dq))
        if self.noise_rate_radps > 0:
            w = lay.rate_radps(meas) + self.rng.normal(size=3) * self.noise_rate_radps
            meas = lay.with_rate(meas, w)
        return meas

    def observe(self, t_s: float, x_true: np.ndarray, u_applied=None) -> np.ndarray:
        """record(x_true), then measure()."""
        self.record(x_true)
        return self.measure()


class EstimatedSensing:
    """Sensors -> estimator -> (latency prediction): estimator ``mekf``."""

    def __init__(
        self,
        suite,
        estimator,
        recorder=None,
        *,
        command_latency_s: float = 0.0,
        control_filter=None,
        monitor=None,
        sun_I=None,
    ):
        self.suite, self.est, self.recorder = suite, estimator, recorder
        self.latency_s = float(command_latency_s)
        self.control_filter = control_filter
        self.monitor = monitor  # radopt.fdir.FaultMonitor (flight software) or None
        self.sun_I = sun_I  # the Sun's inertial direction as the flight software knows it
        self.last = None  # the last StateEstimate (at the sample time)
        self._t_prev: float | None = None
        self.control_history: list = []  # (t, q the controller saw, q true) with a filter

    def set_environment(self, params) -> None:
        """This moment's model parameters (in orbit) for the estimator and the control
        filter, which predict with the model."""
        self.est.set_environment(params)
        if self.control_filter is not None:
            self.control_filter._p = params.to_vector()
        if self.monitor is not None:
            self.monitor.set_environment(params)

    def _watch(self, t_s: float, meas: list, u_applied):
        """The fault monitor's look at this step's measurements (in place: an isolated
        thermistor's reading becomes the fault filter's estimate of its vane, which carries
        the heat biases it learnt); the currents the filters then predict with (an isolated
        TED at the current it was found to carry)."""
        mon = self.monitor
        u = np.zeros(self.est.model.nu) if u_applied is None else np.asarray(u_applied, float)
        for k, m in enumerate(meas):
            if isinstance(m, ThermistorMeasurement):
                mon.on_thermistors(m.t_s, m.T_K, u)
                if mon.dropped_thermistors:  # such a vane is flown on the fault filter's model
                    T = m.T_K.copy()
                    i = mon.dropped_thermistors
                    T[i] = mon.filter.T_K[i]
                    meas[k] = ThermistorMeasurement(m.t_s, T)
        mon.advance(t_s, u)  # to this step with the command held over it (between readings)
        own = any(
            isinstance(m, StarTrackerMeasurement) and m.source == "star_tracker" for m in meas
        )
        mon.on_star_tracker(t_s, own, self._star_tracker_explained(t_s))
        if u_applied is None or not mon.known_currents_A:
            return u_applied
        u = u.copy()
        for j, i in mon.known_currents_A.items():
            u[j] = i
        return u

    def _star_tracker_explained(self, t_s: float) -> bool:
        """True if the flight software expects no star-tracker solution at t_s, from what it
        knows: the configured outages, the Sun within the exclusion cone of its estimated
        boresight, its estimated rate past the tracking limits."""
        c = self.suite.config.star_tracker
        if c.in_outage(t_s):
            return True
        e = self.last
        if e is None:
            return False
        lay = self.est.layout
        if (c.max_rate_cross_radps > 0 or c.max_rate_roll_radps > 0) and c.too_fast(
            lay.rate_radps(e.x)
        ):
            return True
        sun = self.sun_I(t_s) if callable(self.sun_I) else self.sun_I
        if sun is None or c.sun_exclusion_rad <= 0:
            return False
        b_I = body_to_inertial(lay.quaternion(e.x), c.boresight)
        return float(b_I @ np.asarray(sun, float)) / np.linalg.norm(sun) > np.cos(
            c.sun_exclusion_rad
        )

    def observe(self, t_s: float, x_true: np.ndarray, u_applied=None) -> np.ndarray:
        """Measurements due by t_s into the estimator; the state the controller acts on."""
        meas = self.suite.sample(t_s, x_true)
        if self.monitor is not None:
            u_applied = self._watch(t_s, meas, u_applied)
        e = self.est.update(t_s, meas, u_applied, x_true=x_true)
        self.last = e
        x = e.x
        cf = self.control_filter
        if cf is not None:
            if self._t_prev is not None:
                cf.predict(e.x, u_applied, t_s - self._t_prev)
            dt = 1.0 if self._t_prev is None else max(t_s - self._t_prev, 1e-9)
            cf.update_attitude(self.est.layout.quaternion(e.x), e.P_attitude_rad2, dt)
            if self.est.last_gyro_mean is not None:
                cf.update_rate(*self.est.last_gyro_mean)
            x = cf.state(e.x)
        self._t_prev = t_s
        if cf is not None:
            lay = self.est.layout
            self.control_history.append((t_s, lay.quaternion(x), lay.quaternion(x_true)))
        if self.recorder is not None:
            self.recorder.record(x_true, e, self.suite.gyro_bias_radps)
        if self.latency_s > 0 and u_applied is not None:
            return self.est.predict_over_latency(self.latency_s, u_applied, x)
        return x


def make_sensing(sc, plant_faults=None, log=None):
    """The sensing a closed-loop scenario asks for ([sensors], [estimator], its seed).

    plant_faults: the plant's radopt.fdir.PlantFaults, which its sensors act out (plant side);
    the flight software's FaultMonitor ([fdir], on the thermal actuator with the estimator)
    sees them only through the readings. log: a callable taking each of its events.
    """
    if sc.estimator.type == "truth":
        return Sensing(
            sc.model.layout,
            delay_steps=sc.delay_steps,
            noise_attitude_arcsec=sc.noise_attitude_arcsec,
            noise_rate_radps=sc.noise_rate_radps,
            seed=sc.seed,
        )

    lay = sc.model.layout
    plant_seq, init_seq = np.random.SeedSequence(sc.seed).spawn(2)

    def target(t_s: float):  # the fine guidance sensor's target: the commanded attitude
        ref = sc.reference_at(t_s)
        return ref.q if ref.track_attitude else None

    sun = getattr(sc.disturbances, "sun_I", None)
    orbit = getattr(sc, "orbit", None)
    if orbit is not None:  # in orbit the Sun moves (and, behind the Earth, blinds nothing)
        tl = orbit.timeline

        def sun(t_s: float):
            k = tl.index(t_s)
            return tl.sun_I[k] if tl.lit[k] > 0 else None

    suite = SensorSuite(sc.sensors, lay, plant_seq, sun_I=sun, target=target, faults=plant_faults)
    # the filter starts from a guess drawn from its own initial covariance, not from the truth
    d = np.random.default_rng(init_seq).normal(size=3) * sc.estimator.initial_attitude_sigma_rad
    q_guess = quat_multiply(lay.quaternion(sc.x0), quat_exp(d))
    x_guess = lay.with_attitude(sc.x0, q_guess)
    est = AttitudeEstimator(
        sc.estimator, sc.sensors, sc.model, sc.controller_params, x_guess, t0_s=0.0
    )
    rec = EstimationRecorder(sc.model.layout, est.type)
    cf = None
    cfg = getattr(sc, "control_filter", None)
    if cfg is None:
        cfg = ControlFilterConfig()
    if cfg.enabled:
        P0 = np.eye(3) * sc.estimator.initial_attitude_sigma_rad**2
        sig_w = sc.sensors.gyro.arw_rad_per_sqrt_s / np.sqrt(sc.sensors.gyro.period_s)
        cf = ControlFilter(sc.model, sc.controller_params, x_guess, P0, sig_w, cfg)
    monitor = None
    if lay.thermal and sc.fdir.monitor:
        T0 = np.concatenate([lay.T_a_K(x_guess), lay.T_b_K(x_guess)])
        monitor = FaultMonitor(
            sc.model, sc.controller_params, T0, sc.sensors.thermistors, sc.fdir, log=log
        )
    return EstimatedSensing(
        suite,
        est,
        rec,
        command_latency_s=sc.command_latency_s,
        control_filter=cf,
        monitor=monitor,
        sun_I=sun,
    )
