"""Checks that answer before IPOPT starts: null manoeuvres, time budgets below a hard bound.

The time bound is the rigid-body bang-bang bound with the largest torque the actuator can give
at all (every pair at dT_max, or the ideal actuator's box corner), plus a bound on the
disturbance torques, so it never rejects a request the spacecraft could fly:

- spin-up: the inertial angular momentum must change by at least | |J w_T| - |J w_0| |, and
  it changes at most at |tau|_max: T >= dH / |tau|_max;
- rest-to-rest slew by theta: |H(t)| <= |tau|_max min(t, T - t) and |w| <= |H| / J_min, so
  theta <= |tau|_max T^2 / (4 J_min): T >= 2 sqrt(theta J_min / |tau|_max).

The thermal lag and the power limit only make the true minimum time longer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radopt.ocp.problem import OcpProblem
from radopt.ocp.transcription import axis_authority_Nm, thermal_lag_s
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K, fibonacci_sphere

NULL_ANGLE_RAD = 1e-9
"""A slew smaller than this (0.2 milli-arcsec) from rest to rest is no manoeuvre at all."""
NULL_RATE_RADPS = 1e-12


def max_torque_norm_Nm(B: np.ndarray, umax: np.ndarray) -> float:
    """Largest |B u| over the box |u_i| <= umax_i (N m): the zonotope's farthest vertex.

    Sampled support directions, each refined by the vertex iteration e <- B u / |B u|,
    u = umax sign(B' e), which only increases |B u| and stops at a vertex.
    """
    D = fibonacci_sphere(2000)
    h = np.abs(D @ B) @ umax
    best = 0.0
    for e in D[np.argsort(h)[-16:]]:
        n_prev = -1.0
        for _ in range(200):
            t = B @ (np.sign(B.T @ e) * umax)
            n = float(np.linalg.norm(t))
            if n <= n_prev * (1 + 1e-14) or n == 0:
                break
            n_prev, e = n, t / n
        best = max(best, n_prev, n)
    return best


def actuator_torque_max_Nm(p: OcpProblem) -> float:
    """Largest torque magnitude the actuator can give (box limits only), N m."""
    if p.model.actuator == "ideal":
        return float(np.linalg.norm(p.limits.torque_max_Nm))
    B = effectiveness_matrix_Nm_per_K(p.spacecraft)
    return max_torque_norm_Nm(B, np.full(B.shape[1], p.limits.dT_max_K))


def disturbance_torque_max_Nm(p: OcpProblem) -> float:
    """An upper bound on the disturbance torques (constant + gravity gradient + SRP), N m."""
    par = p.params
    J = np.linalg.eigvalsh(par.inertia_kgm2)
    gg = abs(par.gravity_gradient_gain_per_s2) * float(J[-1] - J[0])
    dims = np.asarray(p.spacecraft.dimensions_m, dtype=float)
    area = 2.0 * (dims[0] * dims[1] + dims[1] * dims[2] + dims[0] * dims[2])
    srp = 4.0 * abs(par.srp_pressure_N_per_m2) * area * float(np.linalg.norm(dims))
    return float(np.linalg.norm(par.torque_const_Nm)) + gg + srp


@dataclass(frozen=True)
class TimeBound:
    """A hard lower bound on the manoeuvre time and how it comes about."""

    lower_s: float
    why: str


def time_lower_bound(p: OcpProblem) -> TimeBound | None:
    """The bang-bang lower bound on the final time; None when none applies (slew not at rest)."""

    tau = actuator_torque_max_Nm(p)
    dist = disturbance_torque_max_Nm(p)
    tau_all = tau + dist
    if not tau_all > 0:
        return None
    J = p.params.inertia_kgm2
    src = (
        f"every pair at dT_max = {p.limits.dT_max_K:g} K"
        if p.model.actuator == "thermal"
        else f"the torque box {p.limits.torque_max_Nm.tolist()} N m"
    )
    if p.maneuver == "spinup":
        dH = abs(np.linalg.norm(J @ p.w_target_radps) - np.linalg.norm(J @ p.w0_radps))
        dw = p.w_target_radps - p.w0_radps
        axis = dw / max(np.linalg.norm(dw), 1e-300)
        T = float(dH / tau_all)
        why = (
            f"an angular-momentum change of {dH:.3g} N m s at the largest torque the actuator "
            f"can give, {tau:.3g} N m ({src}; {axis_authority_Nm(p, axis):.3g} N m about the "
            "spin axis alone)"
        )
    else:
        if np.linalg.norm(p.w0_radps) > NULL_RATE_RADPS:
            return None  # not from rest: no simple bound
        th = p.rotation_angle_rad
        j_min = float(np.linalg.eigvalsh(J)[0])
        T = float(2.0 * np.sqrt(th * j_min / tau_all))
        why = (
            f"a rest-to-rest slew of {np.degrees(th):.4g} deg with the smallest inertia "
            f"{j_min:.4g} kg m^2 at the largest torque the actuator can give, {tau:.3g} N m "
            f"({src})"
        )
    if dist > 0.01 * tau:
        why += f", disturbances up to {dist:.3g} N m included"
    return TimeBound(T, why)


def is_null_maneuver(p: OcpProblem) -> bool:
    """True if the target is the initial state: a slew by (a multiple of 360 deg) from rest."""
    if p.maneuver != "slew":
        return bool(np.linalg.norm(p.w_target_radps - p.w0_radps) <= NULL_RATE_RADPS)
    return bool(
        p.rotation_angle_rad <= NULL_ANGLE_RAD
        and np.linalg.norm(p.w0_radps - p.w_target_radps) <= NULL_RATE_RADPS
    )


def time_budget_message(p: OcpProblem, bound: TimeBound | None) -> str | None:
    """Why the allowed time cannot be enough (None if it may be), naming the limit."""
    if bound is None:
        return None
    key, allowed = (
        ("final_time_s", p.final_time_s) if p.final_time_s is not None else ("max_time_s", None)
    )
    allowed = p.max_time_s if allowed is None else allowed
    if allowed >= bound.lower_s:
        return None
    lag = " (the thermal lag adds more)" if p.model.actuator == "thermal" else ""
    return (
        f"{p.name}: problem.{key} = {allowed:g} s is below the bang-bang bound "
        f"{bound.lower_s:.4g} s for {bound.why}; allow at least that{lag}"
    )


TIGHT_BUDGET_FACTOR = 1.5
"""A time budget below this multiple of the rigid bang-bang estimate (plus the thermal lag) is
tight: the request may be infeasible, and IPOPT slow to find out; the pre-check says so."""


def rigid_time_estimate_s(p: OcpProblem) -> float:
    """Rigid-body bang-bang time at the actuator's authority along the manoeuvre axis, s.

    Rest-to-rest slew by theta about e: 2 sqrt(theta e'Je / tau_e); spin-up: |J dw| / tau_e
    with tau_e the largest torque along e (LP over the dT box). Not a hard bound (a free slew
    can beat the eigenaxis), the time the eigenaxis manoeuvre would take without thermal lag.
    """

    J = p.params.inertia_kgm2
    if p.maneuver == "slew":
        e = p.rotation_axis_body
        return float(
            2.0 * np.sqrt(p.rotation_angle_rad * float(e @ J @ e) / axis_authority_Nm(p, e))
        )
    dw = p.w_target_radps - p.w0_radps
    e = dw / max(float(np.linalg.norm(dw)), 1e-300)
    return float(np.linalg.norm(J @ dw) / axis_authority_Nm(p, e))


def time_budget_note(p: OcpProblem, bound: TimeBound | None) -> str | None:
    """How tight the allowed time is, when it is tight (None otherwise), naming the key.

    Tight: below TIGHT_BUDGET_FACTOR times the rigid bang-bang estimate along the axis plus the
    thermal lag of the time guess. E.g. ``problem.max_time_s = 2400 s is only 1.02x the
    bang-bang bound 2356 s ...``. Slews that do not start at rest get no note.
    """

    if bound is None:
        return None
    key = "final_time_s" if p.final_time_s is not None else "max_time_s"
    allowed = p.final_time_s if p.final_time_s is not None else p.max_time_s
    rigid = rigid_time_estimate_s(p)
    lag = thermal_lag_s(p)
    estimate = rigid + lag
    if allowed >= TIGHT_BUDGET_FACTOR * estimate:
        return None
    kind = "rest-to-rest slew" if p.maneuver == "slew" else "spin-up (J dw / tau)"
    lag_txt = f" plus a thermal lag of about {lag:.3g} s" if lag > 0 else ""
    return (
        f"tight time budget: problem.{key} = {allowed:g} s is only {allowed / bound.lower_s:.3g}x "
        f"the hard bang-bang bound {bound.lower_s:.4g} s and {allowed / estimate:.3g}x the "
        f"{kind} bang-bang time {rigid:.4g} s along the axis{lag_txt}: the request may be "
        "infeasible, and IPOPT slow to decide it (`radopt solve --time-limit S` caps the solve)"
    )


__all__ = [
    "TIGHT_BUDGET_FACTOR",
    "TimeBound",
    "actuator_torque_max_Nm",
    "disturbance_torque_max_Nm",
    "is_null_maneuver",
    "max_torque_norm_Nm",
    "rigid_time_estimate_s",
    "time_budget_message",
    "time_budget_note",
    "time_lower_bound",
]
