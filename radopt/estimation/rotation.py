"""Rotation-vector helpers for the estimation package: exp/log maps, skew, attitude error.

Quaternions are scalar first, Hamilton, body -> inertial (radopt.dynamics.quaternion). A
rotation vector phi (rad) is the axis times the angle; exp(phi) = [cos(|phi|/2),
sin(|phi|/2) phi/|phi|] and log is its inverse on the shortest arc (scalar part >= 0).
A body-frame perturbation composes on the right: q_true = q_est (x) exp(dtheta_B).
"""

from __future__ import annotations

import math

import numpy as np

from radopt.dynamics.quaternion import quat_conjugate, quat_multiply

# the shared Hamilton product and conjugate (radopt.dynamics.quaternion), under short names
qmul = quat_multiply
qconj = quat_conjugate


def qnormalise(q: np.ndarray) -> np.ndarray:
    """q / |q|."""
    return q / math.sqrt(float(q @ q))


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix [v x] with [v x] a = v x a."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def quat_exp(phi_rad: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation vector phi (rad): [cos(a/2), sin(a/2) phi/a], a = |phi|."""
    x, y, z = float(phi_rad[0]), float(phi_rad[1]), float(phi_rad[2])
    a2 = x * x + y * y + z * z
    if a2 < 1e-16:
        # series: cos(a/2) = 1 - a^2/8, sin(a/2)/a = 1/2 - a^2/48
        c, s = 1.0 - a2 / 8.0, 0.5 - a2 / 48.0
    else:
        a = math.sqrt(a2)
        c, s = math.cos(0.5 * a), math.sin(0.5 * a) / a
    return np.array([c, s * x, s * y, s * z])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of unit q on the shortest arc: 2 atan2(|v|, |q0|) v / |v|."""
    q0, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    if q0 < 0:
        q0, x, y, z = -q0, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    k = 2.0 / max(q0, 1e-300) if s < 1e-12 else 2.0 * math.atan2(s, q0) / s
    return np.array([k * x, k * y, k * z])


def attitude_error_rad(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """Body-frame rotation vector e (rad) with q_true = q_est (x) exp(e): the filter's error."""
    return quat_log(qmul(qconj(q_est), q_true))


def attitude_errors_rad(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """attitude_error_rad over stacks of quaternions (k, 4) -> (k, 3), rad."""
    qe = np.atleast_2d(np.asarray(q_est, dtype=float))
    qt = np.atleast_2d(np.asarray(q_true, dtype=float))
    return np.array([attitude_error_rad(a, b) for a, b in zip(qe, qt, strict=True)])
