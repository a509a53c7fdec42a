"""Attainable moment set: the zonotope of box limits, shrunk by the power limit and failures.

For box limits the set {B u : |u_i| <= umax_i} is a zonotope with support function
``h(n) = sum_i umax_i |n . B_i|``. With the power limit sum c_i u_i^2 <= P the support
point in direction n maximises sum g_i u_i (g = B' n) and is
``u_i = clip(g_i / (2 lam c_i), -umax_i, umax_i)`` with lam >= 0 set so the power binds (or
lam = 0 if the box alone is within the power budget).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from radopt.allocation.problem import AllocationProblem
from radopt.spacecraft.geometry import fibonacci_sphere, max_torque_along

if TYPE_CHECKING:  # scipy.spatial loads on first use (~0.5 s): not on the allocate path
    from scipy.spatial import ConvexHull

# max_torque_along and fibonacci_sphere live in the spacecraft layer (geometry needs them);
# they stay importable from here.
__all__ = [
    "AttainableSet",
    "attainable_set",
    "fibonacci_sphere",
    "max_torque_along",
    "support_point",
    "zonotope_volume_Nm3",
]


def support_point(B, umax, c, power_max, n_dir) -> np.ndarray:
    """u (n,) maximising n_dir . B u over the box and, if finite, the power limit."""
    g = B.T @ n_dir
    u = np.sign(g) * umax
    if not np.isfinite(power_max) or c @ (u * u) <= power_max:
        return u
    lo_l, hi_l = 0.0, 1.0

    def u_of(lam):
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(c > 0, g / (2 * lam * c), np.sign(g) * np.inf)
        return np.clip(x, -umax, umax)

    while c @ u_of(hi_l) ** 2 > power_max:
        hi_l *= 4.0
    for _ in range(80):
        mid = 0.5 * (lo_l + hi_l)
        if mid == 0 or c @ u_of(mid) ** 2 > power_max:
            lo_l = mid
        else:
            hi_l = mid
    return u_of(hi_l)


@dataclass(frozen=True)
class AttainableSet:
    """Sampled boundary of an attainable torque set (N m) and its volume."""

    label: str
    points_Nm: np.ndarray
    hull: ConvexHull  # scipy.spatial.ConvexHull
    volume_Nm3: float
    axis_authority_Nm: np.ndarray

    def contains(self, tau_Nm: np.ndarray, tol: float = 1e-12) -> bool:
        """True if tau lies inside the sampled hull (the hull is inscribed in the true set)."""
        eq = self.hull.equations
        return bool(np.all(eq[:, :3] @ tau_Nm + eq[:, 3] <= tol))


def attainable_set(
    problem: AllocationProblem, *, power: bool = True, n_dirs: int = 1500, label: str = ""
) -> AttainableSet:
    """Attainable set of `problem` (its failures and, if power, its power limit)."""
    free = np.setdiff1d(np.arange(problem.n), [i for i, _ in problem.failed])
    fixed = np.array([i for i, _ in problem.failed], dtype=int)
    u_fix = np.array([v for _, v in problem.failed])
    B = problem.B_Nm_per_K[:, free]
    umax = problem.dT_max_K[free]
    c = problem.power_coeff_W_per_K2[free]
    P = problem.power_max_W if power else np.inf
    if np.isfinite(P) and fixed.size:
        P = P - problem.power_coeff_W_per_K2[fixed] @ u_fix**2
    offset = problem.B_Nm_per_K[:, fixed] @ u_fix if fixed.size else np.zeros(3)
    dirs = fibonacci_sphere(n_dirs)
    pts = np.array([B @ support_point(B, umax, c, P, d) for d in dirs]) + offset
    from scipy.spatial import ConvexHull

    try:
        hull = ConvexHull(pts)
        vol = float(hull.volume)
    except Exception:  # noqa: BLE001 - flat set after losing a direction
        hull = ConvexHull(pts, qhull_options="QJ")
        vol = 0.0
    auth = np.array([max(0.0, float(np.max(pts @ e))) for e in np.eye(3)])
    return AttainableSet(label, pts, hull, vol, auth)


def zonotope_volume_Nm3(B: np.ndarray, umax: np.ndarray) -> float:
    """Exact volume of the box zonotope: 8 sum_{i<j<k} |det(g_i, g_j, g_k)|, g = umax B."""
    G = (B * umax[None, :]).T
    n = G.shape[0]
    vol = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            cr = np.cross(G[i], G[j])
            vol += np.abs(G[j + 1 :] @ cr).sum()
    return 8.0 * vol
