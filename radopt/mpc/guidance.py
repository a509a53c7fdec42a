"""References that move: nadir (LVLH), Sun and inertial-target pointing along an orbit.

Each guidance gives the Reference at a time t (attitude and body rate); controllers carry it
over their horizon with Reference.propagated. The attitude puts a body axis b1 on a
direction d1 and a second body axis b2 as close as it can to a direction d2:
R = [d1, d2', d1 x d2'] [b1, b2', b1 x b2']^T with the primes made orthogonal to the first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from radopt.dynamics.quaternion import quat_multiply, rotation_matrix_body_to_inertial
from radopt.environment.frames import GMST_RATE_RADPS, ecef_to_eci, geodetic_to_ecef
from radopt.environment.orbit import j2_acceleration
from radopt.environment.timeline import EnvironmentTimeline
from radopt.mpc.base import Reference


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (scalar first, q0 >= 0) of a body-to-inertial rotation matrix
    (Shepperd's method: the largest of the four squared components first)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    d = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    i = int(np.argmax(d))
    if i == 0:
        q0 = 0.5 * np.sqrt(1.0 + tr)
        q = np.array(
            [
                q0,
                (R[2, 1] - R[1, 2]) / (4 * q0),
                (R[0, 2] - R[2, 0]) / (4 * q0),
                (R[1, 0] - R[0, 1]) / (4 * q0),
            ]
        )
    elif i == 1:
        q1 = 0.5 * np.sqrt(1.0 + 2 * R[0, 0] - tr)
        q = np.array(
            [
                (R[2, 1] - R[1, 2]) / (4 * q1),
                q1,
                (R[0, 1] + R[1, 0]) / (4 * q1),
                (R[0, 2] + R[2, 0]) / (4 * q1),
            ]
        )
    elif i == 2:
        q2 = 0.5 * np.sqrt(1.0 + 2 * R[1, 1] - tr)
        q = np.array(
            [
                (R[0, 2] - R[2, 0]) / (4 * q2),
                (R[0, 1] + R[1, 0]) / (4 * q2),
                q2,
                (R[1, 2] + R[2, 1]) / (4 * q2),
            ]
        )
    else:
        q3 = 0.5 * np.sqrt(1.0 + 2 * R[2, 2] - tr)
        q = np.array(
            [
                (R[1, 0] - R[0, 1]) / (4 * q3),
                (R[0, 2] + R[2, 0]) / (4 * q3),
                (R[1, 2] + R[2, 1]) / (4 * q3),
                q3,
            ]
        )
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def _triad(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Columns a, b' (b without its part along a), a x b', all unit."""
    a = a / np.linalg.norm(a)
    b = b - (b @ a) * a
    b = b / np.linalg.norm(b)
    return np.column_stack([a, b, np.cross(a, b)])


def aligned_attitude(b1_B, b2_B, d1_I, d2_I) -> np.ndarray:
    """The attitude (quaternion) putting body axis b1 on d1 and b2 as near d2 as it can."""
    R = (
        _triad(np.asarray(d1_I, float), np.asarray(d2_I, float))
        @ _triad(np.asarray(b1_B, float), np.asarray(b2_B, float)).T
    )
    return quat_from_matrix(R)


@dataclass(frozen=True)
class NadirGuidance:
    """LVLH pointing: boresight_B to the Earth's centre, along_track_B along the velocity.

    The body rate is the LVLH frame's, h / |r|^2 about the orbit normal (exact for a
    Keplerian orbit; the J2 turn of the plane, about 1e-7 rad/s, is left to the feedback).
    """

    track_attitude: ClassVar[bool] = True  # as a Reference's: an attitude is tracked
    timeline: EnvironmentTimeline
    boresight_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    along_track_B: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def at(self, t_s: float) -> Reference:
        tl = self.timeline
        k = tl.index(t_s)
        r, v = tl.r_m[k], tl.v_mps[k]
        q = aligned_attitude(self.boresight_B, self.along_track_B, -r, v)
        w_I = np.cross(r, v) / float(r @ r)
        R = np.asarray(rotation_matrix_body_to_inertial(q), float)
        ref = Reference(q, R.T @ w_I, True)
        ref = ref.propagated(t_s - float(tl.t_s[k]))  # between samples
        return Reference(ref.q, ref.w_radps, True, source=self, t_s=t_s)


@dataclass(frozen=True)
class DirectionGuidance:
    """A body axis to an inertial direction: the Sun ("sun", from the timeline) or a fixed
    target_I ("target"); the roll about it is the one that keeps roll_B nearest roll_I."""

    track_attitude: ClassVar[bool] = True
    timeline: EnvironmentTimeline | None
    axis_B: tuple[float, float, float]
    roll_B: tuple[float, float, float]
    roll_I: tuple[float, float, float]
    target_I: tuple[float, float, float] | None = None  # None: the Sun

    def direction_I(self, t_s: float) -> np.ndarray:
        if self.target_I is not None:
            d = np.asarray(self.target_I, float)
        else:
            d = self.timeline.sun_I[self.timeline.index(t_s)]
        return d / np.linalg.norm(d)

    def at(self, t_s: float) -> Reference:
        d = self.direction_I(t_s)
        roll_I = np.asarray(self.roll_I, float)
        if abs(roll_I @ d) > 0.999 * np.linalg.norm(roll_I):  # roll axis along d: any other
            roll_I = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
        # the Sun moves 1 deg a day: its rate is left to the feedback
        q = aligned_attitude(self.axis_B, self.roll_B, d, roll_I)
        return Reference(q, np.zeros(3), True, source=self, t_s=t_s)


@dataclass(frozen=True)
class GroundTargetGuidance:
    """boresight_B at a point on the ground (geodetic latitude, longitude, height), the
    second axis nearest the velocity. Rate and acceleration by central differences of the
    attitude over +-h_s (the direction turns fastest at the pass's closest approach)."""

    track_attitude: ClassVar[bool] = True
    timeline: EnvironmentTimeline
    lat_rad: float
    lon_rad: float
    h_m: float = 0.0
    boresight_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    second_axis_B: tuple[float, float, float] = (1.0, 0.0, 0.0)
    h_s: float = 0.5

    def target_I(self, t_s: float) -> np.ndarray:
        """The target's ECI position at t_s, m (the Earth turned by its rotation angle)."""
        tl = self.timeline
        k = tl.index(t_s)
        era = float(tl.gmst_rad[k]) + GMST_RATE_RADPS * (t_s - float(tl.t_s[k]))
        return ecef_to_eci(geodetic_to_ecef(self.lat_rad, self.lon_rad, self.h_m), era)

    def _state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The spacecraft's position and velocity at t_s: quintic Hermite between the two
        samples around it on their positions, velocities and (two-body + J2) accelerations,
        smooth to the second derivative through them, so the differences of the attitude
        see no kink; past the last sample, constant acceleration."""
        tl = self.timeline
        k = tl.index(t_s)
        r0, v0 = tl.r_m[k], tl.v_mps[k]
        a0 = j2_acceleration(r0)
        if k + 1 >= tl.t_s.size:
            dt = t_s - float(tl.t_s[k])
            return r0 + v0 * dt + 0.5 * a0 * dt**2, v0 + a0 * dt
        r1, v1 = tl.r_m[k + 1], tl.v_mps[k + 1]
        a1 = j2_acceleration(r1)
        T = float(tl.t_s[k + 1] - tl.t_s[k])
        u = (t_s - float(tl.t_s[k])) / T
        u2, u3, u4, u5 = u**2, u**3, u**4, u**5
        h = (
            1 - 10 * u3 + 15 * u4 - 6 * u5,
            u - 6 * u3 + 8 * u4 - 3 * u5,
            0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5,
            0.5 * u3 - u4 + 0.5 * u5,
            -4 * u3 + 7 * u4 - 3 * u5,
            10 * u3 - 15 * u4 + 6 * u5,
        )
        d = (
            -30 * u2 + 60 * u3 - 30 * u4,
            1 - 18 * u2 + 32 * u3 - 15 * u4,
            u - 4.5 * u2 + 6 * u3 - 2.5 * u4,
            1.5 * u2 - 4 * u3 + 2.5 * u4,
            -12 * u2 + 28 * u3 - 15 * u4,
            30 * u2 - 60 * u3 + 30 * u4,
        )
        parts = (r0, T * v0, T**2 * a0, T**2 * a1, T * v1, r1)
        r = sum(c * p for c, p in zip(h, parts, strict=True))
        v = sum(c * p for c, p in zip(d, parts, strict=True)) / T
        return r, v

    def attitude(self, t_s: float) -> np.ndarray:
        r, v = self._state(t_s)
        return aligned_attitude(self.boresight_B, self.second_axis_B, self.target_I(t_s) - r, v)

    def elevation_deg(self, t_s: float) -> float:
        """The spacecraft's elevation seen from the target, deg (negative: below its
        horizon)."""
        r, _ = self._state(t_s)
        p = self.target_I(t_s)
        up = p / np.linalg.norm(p)
        los = (r - p) / np.linalg.norm(r - p)
        return float(np.degrees(np.arcsin(np.clip(up @ los, -1.0, 1.0))))

    def at(self, t_s: float) -> Reference:
        h = self.h_s
        q_m, q0, q_p = (self.attitude(t_s + d) for d in (-h, 0.0, h))
        w_m = _rate_between(q_m, q0, h)
        w_p = _rate_between(q0, q_p, h)
        return Reference(
            q0, 0.5 * (w_m + w_p), True, dw_radps2=(w_p - w_m) / h, source=self, t_s=t_s
        )


def _rate_between(q_a: np.ndarray, q_b: np.ndarray, dt_s: float) -> np.ndarray:
    """The constant body rate taking attitude q_a to q_b in dt_s, rad/s."""
    dq = quat_multiply(q_a * np.array([1.0, -1.0, -1.0, -1.0]), q_b)
    if dq[0] < 0:
        dq = -dq
    s = float(np.linalg.norm(dq[1:]))
    if s < 1e-15:
        return np.zeros(3)
    return 2.0 * np.arctan2(s, dq[0]) * dq[1:] / s / dt_s
