"""Disturbance torques: solar radiation pressure on a faceted box, gravity gradient, constant.

SRP on one flat facet (area A, outward unit normal n, sun unit vector s from the spacecraft to
the sun, cos(theta) = n . s > 0 only for lit facets), after Wertz, *Spacecraft Attitude
Determination and Control* (1978), §17.2 and Montenbruck & Gill (2000) §3.4:

    F = -P A cos(theta) [ (1 - rho_s) s + 2 (rho_s cos(theta) + rho_d / 3) n ]

with P = 1367 W/m^2 / c at 1 AU, rho_s, rho_d the specular and diffuse fractions. The torque is
(r_c + delta) x F, r_c the facet centre from the geometric centre and delta the centre-of-
pressure offset relative to the centre of mass (cp_offset - com_offset). Eclipse is not
modelled.

Gravity gradient (nadir unit vector o in body axes, r the orbit radius):
``tau = 3 mu / r^3 * o x (J o)`` (Wertz 1978, eq. 17-46).

Aerodynamic torque in free-molecular flow on the same facets (Wertz 1978 §17.2; Vallado 2013
§8.6.2 for the flat-plate drag coefficient): with w the unit wind (the spacecraft's velocity
relative to the co-rotating atmosphere) in body axes and q = C_D rho |v|^2 / 2,

    F = -q A max(0, n . w) w,        tau = (r_c + delta) x F

on each facet facing the wind. Residual magnetic dipole m (A m^2, body) in the field B (T,
body): ``tau = m x B`` (Wertz 1978 §17.3).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from radopt.physics._backend import is_casadi
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.spacecraft.geometry import fibonacci_sphere

MU_EARTH_M3_PER_S2 = 3.986004418e14
R_EARTH_M = 6_378_137.0


def box_facets(dimensions_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(normals (6, 3), centres (6, 3) m, areas (6,) m^2) of a box centred at the origin."""
    d = np.asarray(dimensions_m, dtype=float)
    normals, centres, areas = [], [], []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            normals.append(n)
            centres.append(n * d[axis] / 2)
            areas.append(d[others[0]] * d[others[1]])
    return np.array(normals), np.array(centres), np.array(areas)


def _pos(x: Any) -> Any:
    return ca.fmax(x, 0) if is_casadi(x) else np.maximum(x, 0.0)


def _cross(a: Any, b: Any) -> Any:
    if is_casadi(a, b):
        return ca.cross(a, b)
    return np.cross(a, b)


def srp_force_torque_body(
    sun_B: Any,
    dimensions_m: np.ndarray,
    specular: float,
    diffuse: float,
    cp_offset_m: np.ndarray,
    pressure_N_per_m2: Any = SOLAR_PRESSURE_1AU_N_PER_M2,
) -> tuple[Any, Any]:
    """SRP force (N) and torque (N m) in body axes for the sun unit vector sun_B (body axes).

    A facet whose normal faces away from the sun contributes nothing (cos clipped at 0); the
    box is convex, so no facet shadows another.
    """
    normals, centres, areas = box_facets(dimensions_m)
    F_tot = 0
    T_tot = 0
    for n, c, A in zip(normals, centres, areas, strict=True):
        cos = _pos(n[0] * sun_B[0] + n[1] * sun_B[1] + n[2] * sun_B[2])
        F = (
            -pressure_N_per_m2
            * A
            * cos
            * ((1 - specular) * sun_B + 2 * (specular * cos + diffuse / 3.0) * n)
        )
        F_tot = F_tot + F
        T_tot = T_tot + _cross(c + np.asarray(cp_offset_m, dtype=float), F)
    return F_tot, T_tot


def aero_force_torque_body(
    wind_B: Any,
    dimensions_m: np.ndarray,
    cp_offset_m: np.ndarray,
    pressure_N_per_m2: Any,
) -> tuple[Any, Any]:
    """Free-molecular drag force (N) and torque (N m) in body axes: the unit wind wind_B
    (body axes), the dynamic pressure C_D rho |v|^2 / 2 (N/m^2); facets facing away from
    the wind feel nothing (the box is convex: none shades another)."""
    normals, centres, areas = box_facets(dimensions_m)
    F_tot = 0
    T_tot = 0
    for n, c, A in zip(normals, centres, areas, strict=True):
        cos = _pos(n[0] * wind_B[0] + n[1] * wind_B[1] + n[2] * wind_B[2])
        F = -pressure_N_per_m2 * A * cos * wind_B
        F_tot = F_tot + F
        T_tot = T_tot + _cross(c + np.asarray(cp_offset_m, dtype=float), F)
    return F_tot, T_tot


def magnetic_torque_body(dipole_Am2: Any, field_B_T: Any) -> Any:
    """tau = m x B, N m: residual dipole m (A m^2) in the field B (T), both body axes."""
    return _cross(dipole_Am2, field_B_T)


def gravity_gradient_torque_body(J: Any, nadir_B: Any, gain_per_s2: Any) -> Any:
    """tau = gain * o x (J o), gain = 3 mu / r^3 (1/s^2), o nadir unit vector in body axes."""
    if is_casadi(J, nadir_B, gain_per_s2):
        return gain_per_s2 * ca.cross(nadir_B, ca.mtimes(J, nadir_B))
    return gain_per_s2 * np.cross(nadir_B, J @ nadir_B)


def gravity_gradient_gain_per_s2(altitude_m: float) -> float:
    """3 mu / r^3 for a circular orbit at altitude_m above the Earth's equatorial radius."""
    r = R_EARTH_M + altitude_m
    return 3.0 * MU_EARTH_M3_PER_S2 / r**3


def nadir_inertial(t_s: float, altitude_m: float) -> np.ndarray:
    """Nadir unit vector (inertial) of a circular equatorial orbit at time t_s (phase 0 at t=0)."""
    r = R_EARTH_M + altitude_m
    n = np.sqrt(MU_EARTH_M3_PER_S2 / r**3)
    return -np.array([np.cos(n * t_s), np.sin(n * t_s), 0.0])


def peak_srp_torque_Nm(dimensions_m, specular, diffuse, cp_offset_m, n_dirs: int = 4000) -> float:
    """Largest SRP torque magnitude over sun directions (sampled sphere), N m."""
    best = 0.0
    for s in fibonacci_sphere(n_dirs):
        _, T = srp_force_torque_body(s, dimensions_m, specular, diffuse, cp_offset_m)
        best = max(best, float(np.linalg.norm(T)))
    return best
