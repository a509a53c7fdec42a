"""The control-allocation problem: one type shared by every method and backend.

Find pair temperature differences u (K) for a commanded body torque tau (N m):

    minimise ||W_tau (B u - tau)||^2 + ||W_u (u - u_pref)||^2
    subject to |u_i| <= dT_max_i, |u_i - u_prev_i| <= r_i dt (optional),
               sum_i c_i u_i^2 <= P_max (steady-state TED power bound), failed pairs fixed.

Internally every method works on the scaled variable v = u / dT_max in [-1, 1] and torques
divided by tau_ref (the largest singular value of B diag(dT_max)), so all data are O(1).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from radopt.errors import InputError
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K
from radopt.spacecraft.thermal import power_coefficients_W_per_K2, steady_power_model

DEFAULT_U_WEIGHT = 1e-3
"""Default regularisation weight on v = u/dT_max, relative to the scaled torque error."""


def _vec(name: str, value, n: int, *, positive: bool = False, nonneg: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise InputError(f"{name} must be > 0, got min {arr.min()!r}")
    if nonneg and np.any(arr < 0):
        raise InputError(f"{name} must be >= 0, got min {arr.min()!r}")
    return arr


@dataclass(frozen=True)
class AllocationProblem:
    """Data of the allocation problem (SI: N m/K, K, W/K^2, W, K/s, s)."""

    B_Nm_per_K: np.ndarray
    dT_max_K: np.ndarray
    power_coeff_W_per_K2: np.ndarray
    power_max_W: float = np.inf
    tau_weight: np.ndarray = field(default_factory=lambda: np.ones(3))
    u_weight: np.ndarray | None = None
    u_pref_K: np.ndarray | None = None
    rate_limit_K_per_s: np.ndarray | None = None
    dt_s: float = 1.0
    failed: tuple[tuple[int, float], ...] = ()
    true_power_fn: Callable[[np.ndarray], float] | None = None

    def __post_init__(self) -> None:
        B = np.asarray(self.B_Nm_per_K, dtype=float)
        if B.ndim != 2 or B.shape[0] != 3 or B.shape[1] < 1:
            raise InputError(f"B_Nm_per_K must have shape (3, n), got {B.shape}")
        if not np.all(np.isfinite(B)):
            raise InputError("B_Nm_per_K must be finite")
        n = B.shape[1]
        object.__setattr__(self, "B_Nm_per_K", B)
        object.__setattr__(self, "dT_max_K", _vec("dT_max_K", self.dT_max_K, n, positive=True))
        object.__setattr__(
            self,
            "power_coeff_W_per_K2",
            _vec("power_coeff_W_per_K2", self.power_coeff_W_per_K2, n, nonneg=True),
        )
        if not (self.power_max_W > 0):
            raise InputError(f"power_max_W must be > 0 (inf for none), got {self.power_max_W!r}")
        object.__setattr__(
            self, "tau_weight", _vec("tau_weight", self.tau_weight, 3, positive=True)
        )
        uw = DEFAULT_U_WEIGHT if self.u_weight is None else self.u_weight
        object.__setattr__(self, "u_weight", _vec("u_weight", uw, n, positive=True))
        up = 0.0 if self.u_pref_K is None else self.u_pref_K
        object.__setattr__(self, "u_pref_K", _vec("u_pref_K", up, n))
        if self.rate_limit_K_per_s is not None:
            object.__setattr__(
                self,
                "rate_limit_K_per_s",
                _vec("rate_limit_K_per_s", self.rate_limit_K_per_s, n, positive=True),
            )
        if not (self.dt_s > 0):
            raise InputError(f"dt_s must be > 0, got {self.dt_s!r}")
        seen = set()
        clean = []
        for item in self.failed:
            try:
                i, val = int(item[0]), float(item[1])
            except (TypeError, ValueError, IndexError):
                raise InputError(f"failed entries must be (index, stuck_K), got {item!r}") from None
            if not 0 <= i < n:
                raise InputError(f"failed pair index {i} out of range 0..{n - 1}")
            if i in seen:
                raise InputError(f"failed pair {i} listed twice")
            if not np.isfinite(val) or abs(val) > self.dT_max_K[i]:
                raise InputError(f"failed pair {i}: stuck value {val!r} K outside its limit")
            seen.add(i)
            clean.append((i, val))
        if len(clean) == n:
            raise InputError(f"all {n} pairs are failed: nothing left to allocate")
        object.__setattr__(self, "failed", tuple(sorted(clean)))

    @property
    def n(self) -> int:
        """Number of pairs."""
        return self.B_Nm_per_K.shape[1]

    @property
    def has_power_limit(self) -> bool:
        """True if a finite power limit applies."""
        return bool(np.isfinite(self.power_max_W))

    def power_bound_W(self, u_K: np.ndarray) -> float:
        """Quadratic power bound sum c_i u_i^2, W (never below the true steady power)."""
        return float(np.dot(self.power_coeff_W_per_K2, np.asarray(u_K) ** 2))

    def power_W(self, u_K: np.ndarray) -> float:
        """True steady-state power if a model was given, else the quadratic bound, W."""
        if self.true_power_fn is not None:
            return float(self.true_power_fn(np.asarray(u_K)))
        return self.power_bound_W(u_K)

    def with_failed(self, failed) -> AllocationProblem:
        """Copy with another set of failed pairs: ints (held at 0) or (index, stuck_K)."""
        items = tuple((f, 0.0) if np.isscalar(f) else tuple(f) for f in failed)
        return replace(self, failed=items)

    def with_power_max(self, power_max_W: float) -> AllocationProblem:
        """Copy with another power limit (inf: none)."""
        return replace(self, power_max_W=power_max_W)


def problem_from_spacecraft(
    sc, *, failed=(), power_max_W: float | None = None, **kw
) -> AllocationProblem:
    """The allocation problem of a Spacecraft, with true steady-state power reporting."""

    items = tuple((f, 0.0) if np.isscalar(f) else tuple(f) for f in failed)
    return AllocationProblem(
        B_Nm_per_K=effectiveness_matrix_Nm_per_K(sc),
        dT_max_K=np.full(sc.n_pairs, sc.limits.dT_max_K),
        power_coeff_W_per_K2=power_coefficients_W_per_K2(sc),
        power_max_W=sc.limits.power_max_W if power_max_W is None else power_max_W,
        failed=items,
        true_power_fn=steady_power_model(sc),
        **kw,
    )
