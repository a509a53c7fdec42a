"""Quaternion algebra, scalar first, Hamilton product, on NumPy arrays and CasADi symbols.

q = [q0, q1, q2, q3] is the attitude of the body relative to inertial: a body vector v_B maps
to inertial as v_I = q (x) (0, v_B) (x) q*, and q_dot = 1/2 q (x) (0, w_B).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from radopt.errors import InputError
from radopt.physics._backend import is_casadi


def _stack(items: list, like: Any) -> Any:
    if is_casadi(like):
        return ca.vertcat(*items)
    return np.array(items, dtype=float)


def quat_multiply(p: Any, q: Any) -> Any:
    """Hamilton product p (x) q."""
    p0, p1, p2, p3 = p[0], p[1], p[2], p[3]
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    return _stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ],
        p if is_casadi(p) else q,
    )


def quat_conjugate(q: Any) -> Any:
    """q* = [q0, -q1, -q2, -q3]."""
    return _stack([q[0], -q[1], -q[2], -q[3]], q)


def quat_derivative(q: Any, w_B_radps: Any) -> Any:
    """q_dot = 1/2 q (x) (0, w_B), w_B the body rate in body axes, rad/s."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    wx, wy, wz = w_B_radps[0], w_B_radps[1], w_B_radps[2]
    return _stack(
        [
            0.5 * (-q1 * wx - q2 * wy - q3 * wz),
            0.5 * (q0 * wx + q2 * wz - q3 * wy),
            0.5 * (q0 * wy - q1 * wz + q3 * wx),
            0.5 * (q0 * wz + q1 * wy - q2 * wx),
        ],
        q if is_casadi(q) else w_B_radps,
    )


def rotation_matrix_body_to_inertial(q: Any) -> Any:
    """R(q) with v_I = R v_B (unit q assumed)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    rows = [
        [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)],
    ]
    if is_casadi(q):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])
    return np.array(rows, dtype=float)


def body_to_inertial(q: Any, v_B: Any) -> Any:
    """v_I = R(q) v_B."""
    return rotation_matrix_body_to_inertial(q) @ v_B


def inertial_to_body(q: Any, v_I: Any) -> Any:
    """v_B = R(q)' v_I."""
    R = rotation_matrix_body_to_inertial(q)
    return R.T @ v_I


def quat_from_axis_angle(axis: Any, angle_rad: float) -> np.ndarray:
    """Unit quaternion of a rotation by angle_rad about axis (normalised here)."""
    a = np.asarray(axis, dtype=float)
    n = np.linalg.norm(a)
    if n == 0 or not np.isfinite(n):
        raise InputError(f"rotation axis must be a non-zero finite vector, got {a.tolist()}")
    a = a / n
    return np.concatenate([[np.cos(angle_rad / 2)], np.sin(angle_rad / 2) * a])


def attitude_error_angle_rad(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Rotation angle between attitudes (sign-invariant), rad; q (..., 4)."""
    q = np.asarray(q, dtype=float)
    d = np.abs(np.sum(q * np.asarray(q_ref, dtype=float), axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def attitude_error_small_rad(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Accurate small attitude error angle, rad: 2 asin |vec(q_ref* (x) q)| (..., 4)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qr = np.asarray(q_ref, dtype=float)
    qr = np.broadcast_to(qr, q.shape)
    # vector part of q_ref* (x) q
    r0, rv = qr[:, 0], -qr[:, 1:]
    q0, qv = q[:, 0], q[:, 1:]
    vec = r0[:, None] * qv + q0[:, None] * rv + np.cross(rv, qv)
    ang = 2.0 * np.arcsin(np.clip(np.linalg.norm(vec, axis=1), 0.0, 1.0))
    return ang


def check_unit_quaternion(name: str, q: Any, tol: float = 1e-6) -> np.ndarray:
    """Validated float array (4,) with |q| = 1 within tol; raises InputError naming `name`."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (4,):
        raise InputError(f"{name} must have 4 components [q0, q1, q2, q3], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {arr.tolist()}")
    n = float(np.linalg.norm(arr))
    if abs(n - 1.0) > tol:
        raise InputError(f"{name} is not a unit quaternion (norm {n:.6g})")
    return arr / n
