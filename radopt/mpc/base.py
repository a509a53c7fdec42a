"""Controller interface shared by every closed-loop controller: step(measurement, t) -> command."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from radopt.dynamics.quaternion import quat_from_axis_angle, quat_multiply
from radopt.status import SolveStatus

StepStatus = SolveStatus
"""Outcome of one controller step: radopt's one status vocabulary (StepStatus.OK is
SolveStatus.OPTIMAL); a step is applied when its status is usable."""


@dataclass
class StepResult:
    """Command (pair currents, A) and what it took to compute it."""

    command: np.ndarray
    status: StepStatus
    solve_time_ms: float
    plan: np.ndarray | None = None  # planned commands, one row per control step from now on
    info: dict = field(default_factory=dict)


SPIN_AXIS_FEEDBACK_MAX_RATE_RADPS = 0.2
"""Spins up to this rate (about 1.9 RPM) feed back the spin axis's inertial direction; faster
ones track the rate only. The actuators' torque builds over ~1.5 s (the inner dT loop, the
vanes' lag), in which a faster spin turns a body-fixed torque by more than 0.3 rad and the
direction loop destabilises (measured on centrifuge_4rpm, 4 RPM: PD 25 300 arcsec RMS with the
feedback, 304 without; spinup_hold, 1 RPM: 5.7 with, 14.5 without; docs/pointing.md)."""


@dataclass(frozen=True)
class Reference:
    """What the controller tracks: attitude (if track_attitude) and body rate.

    dw_radps2: the reference's body angular acceleration (fed forward; None: zero). source,
    t_s: the guidance it came from (radopt.mpc.guidance: .at(t) -> Reference) and its time,
    so it can be carried over a horizon exactly.
    """

    q: np.ndarray
    w_radps: np.ndarray
    track_attitude: bool = True
    dw_radps2: np.ndarray | None = field(default=None, compare=False)
    source: Any = field(default=None, compare=False, repr=False)
    t_s: float = field(default=0.0, compare=False)

    def propagated(self, tau_s: float) -> Reference:
        """The reference tau_s seconds on: its guidance's at t_s + tau_s if it has one, else
        a tracked attitude turning at its body rate w (q (x) exp(w tau / 2), exact for a rate
        constant in the body, as nadir pointing on a circular orbit); holds, slews and spins
        are unchanged."""
        if self.source is not None and tau_s != 0.0:
            return self.source.at(self.t_s + tau_s)
        n = float(np.linalg.norm(self.w_radps))
        if not self.track_attitude or n < 1e-15 or tau_s == 0.0:
            return self
        dq = quat_from_axis_angle(np.asarray(self.w_radps) / n, n * tau_s)
        return Reference(quat_multiply(self.q, dq), self.w_radps, True)

    def feedforward_torque_Nm(self, inertia_kgm2: np.ndarray) -> np.ndarray:
        """The torque that makes the body follow a tracked attitude's rate and acceleration:
        J dw + w x (J w) (Euler's equation); zero for holds and spins."""
        if not self.track_attitude:
            return np.zeros(3)
        J = np.asarray(inertia_kgm2, dtype=float)
        w = np.asarray(self.w_radps, dtype=float)
        tau = np.cross(w, J @ w)
        if self.dw_radps2 is not None:
            tau = tau + J @ np.asarray(self.dw_radps2, dtype=float)
        return tau

    def line_of_sight_B(self, boresight_B) -> np.ndarray:
        """The body axis pointing is scored on: the spin axis of a spin, else (a tracked
        attitude, or a spin at 0 rpm, which has no axis) the boresight; unit."""
        n = float(np.linalg.norm(self.w_radps))
        if self.track_attitude or n < 1e-12:
            return np.asarray(boresight_B, dtype=float)
        return np.asarray(self.w_radps, dtype=float) / n


def stage_references(ref: Reference, n_stages: int, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The reference at the end of each of n_stages intervals of dt_s from now: (quaternions
    (n_stages, 4), body rates rad/s (n_stages, 3)), as Reference.propagated carries it (a
    guidance's own trajectory, a body-fixed turn); holds, slews and spins repeat."""
    q = np.tile(np.asarray(ref.q, dtype=float), (n_stages, 1))
    w = np.tile(np.asarray(ref.w_radps, dtype=float), (n_stages, 1))
    moving = ref.source is not None or np.any(np.asarray(ref.w_radps) != 0)
    if ref.track_attitude and moving:  # stage k is scored at the end of its interval
        for k in range(n_stages):
            r = ref.propagated((k + 1) * dt_s)
            q[k], w[k] = r.q, r.w_radps
    return q, w


class Controller:
    """Base class. Subclasses implement step(); failed pairs are announced by set_failed."""

    name = "?"

    def step(self, x_meas: np.ndarray, t_s: float, ref: Reference) -> StepResult:
        """Command to hold over the next interval, from the measured state at time t_s."""
        raise NotImplementedError

    def set_failed(self, failed: list[int]) -> None:  # noqa: B027 - optional hook
        """Pairs that no longer respond to their commands (the supervisor sends them zero)."""

    def set_failed_currents(self, currents_A: dict[int, float]) -> None:  # noqa: B027
        """The currents failed pairs carry whatever is commanded (a stuck TED: its current;
        an open one: 0), A, as the fault monitor found them. A controller that predicts the
        vane temperatures flies the failed pairs at these."""

    def set_environment(self, params) -> None:
        """The model parameters (radopt.dynamics.params.ModelParams) of this moment of the
        orbit: the Sun, its pressure, the nadir, the wind, the field (what the flight
        software knows). A controller that predicts from self.params takes them here."""
        if hasattr(self, "params"):
            self.params = params


def governed_reference(q_meas: np.ndarray, ref: Reference, max_error_rad: float) -> Reference:
    """Carrot reference: at most max_error_rad from the measured attitude along the geodesic.

    Short-horizon controllers cannot see a whole large slew; chasing a carrot that moves ahead
    of the spacecraft bounds the approach rate, so each of them can still stop in time.
    """
    if not ref.track_attitude or not np.isfinite(max_error_rad):
        return ref

    qe = quat_multiply(q_meas * np.array([1, -1, -1, -1]), ref.q)
    if qe[0] < 0:
        qe = -qe
    ang = 2.0 * np.arccos(min(1.0, qe[0]))
    if ang <= max_error_rad:
        return ref
    axis = qe[1:] / np.linalg.norm(qe[1:])
    q_c = quat_multiply(q_meas, quat_from_axis_angle(axis, max_error_rad))
    return Reference(q_c, ref.w_radps, True)
