"""State and control layout of the attitude model: the one place that knows where things sit.

State x (thermal actuator, n pairs): ``[q (4), w_radps (3), T_a_K (n), T_b_K (n)]`` — the
attitude quaternion (scalar first, Hamilton, body -> inertial), the body rate in rad/s and the
two vane temperatures of every pair in K (vane a is the one that is hot for dT = T_a - T_b > 0).
The idealised actuator has ``[q, w_radps]`` only.

Controls u: signed TED currents in A, one per pair (``"pair"``: I_a = +i, I_b = -i), one per
TED (``"ted"``: ``[I_a (n), I_b (n)]``), or, for the idealised actuator, the body torque in N m.

Every accessor works on a 1-D NumPy state, on a stack of states (trajectory ``X[k, :]``, the
last axis is the state) and on a CasADi column vector.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from radopt.errors import InputError

_CASADI = (ca.SX, ca.MX, ca.DM)


def pair_tag(i: int, n_pairs: int) -> str:
    """Zero-padded pair index for column names (at least two digits: 03 of 24)."""
    return f"{i:0{max(2, len(str(max(n_pairs - 1, 0))))}d}"


def _take(x: Any, sl: slice) -> Any:
    if isinstance(x, _CASADI):
        return x[sl]
    return np.asarray(x)[..., sl]


@dataclass(frozen=True)
class StateLayout:
    """Named slices of the state vector (see the module docstring)."""

    n_pairs: int
    thermal: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.n_pairs, int) or self.n_pairs < 0:
            raise InputError(f"StateLayout: n_pairs must be an integer >= 0, got {self.n_pairs!r}")

    # -- slices --------------------------------------------------------------------------------
    @property
    def q(self) -> slice:
        """Attitude quaternion (scalar first)."""
        return slice(0, 4)

    @property
    def w(self) -> slice:
        """Body rate, rad/s."""
        return slice(4, 7)

    @property
    def attitude_rate(self) -> slice:
        """Quaternion and body rate together (the rigid-body part)."""
        return slice(0, 7)

    @property
    def T_a(self) -> slice:
        """Temperature of vane a of every pair, K."""
        self._need_thermal("T_a")
        return slice(7, 7 + self.n_pairs)

    @property
    def T_b(self) -> slice:
        """Temperature of vane b of every pair, K."""
        self._need_thermal("T_b")
        return slice(7 + self.n_pairs, 7 + 2 * self.n_pairs)

    @property
    def T(self) -> slice:
        """Every vane temperature, [T_a, T_b], K."""
        self._need_thermal("T")
        return slice(7, 7 + 2 * self.n_pairs)

    @property
    def nx(self) -> int:
        """Length of the state vector."""
        return 7 + (2 * self.n_pairs if self.thermal else 0)

    def slices(self) -> dict[str, slice]:
        """Slices by name: q, w_radps and, for the thermal actuator, T_a_K, T_b_K."""
        out = {"q": self.q, "w_radps": self.w}
        if self.thermal:
            out.update(T_a_K=self.T_a, T_b_K=self.T_b)
        return out

    def _need_thermal(self, what: str) -> None:
        if not self.thermal:
            raise InputError(f"the ideal-actuator state has no vane temperatures ({what})")

    # -- reading -------------------------------------------------------------------------------
    def quaternion(self, x: Any) -> Any:
        """Attitude quaternion of x (scalar first)."""
        return _take(x, self.q)

    def rate_radps(self, x: Any) -> Any:
        """Body rate of x, rad/s."""
        return _take(x, self.w)

    def T_a_K(self, x: Any) -> Any:
        """Vane-a temperatures of x, K."""
        return _take(x, self.T_a)

    def T_b_K(self, x: Any) -> Any:
        """Vane-b temperatures of x, K."""
        return _take(x, self.T_b)

    def dT_K(self, x: Any) -> Any:
        """Pair temperature differences T_a - T_b of x, K."""
        return self.T_a_K(x) - self.T_b_K(x)

    def column_names(self) -> list[str]:
        """Names with units of the state's entries, for CSV headers: q_w, q_x, q_y, q_z (unit
        quaternion, dimensionless), w_x_radps, ..., Ta_00_K, ..., Tb_00_K, ..."""
        cols = ["q_w", "q_x", "q_y", "q_z", "w_x_radps", "w_y_radps", "w_z_radps"]
        if self.thermal:
            n = self.n_pairs
            cols += [f"Ta_{pair_tag(i, n)}_K" for i in range(n)]
            cols += [f"Tb_{pair_tag(i, n)}_K" for i in range(n)]
        return cols

    # -- writing (NumPy) -----------------------------------------------------------------------
    def pack(self, q: Any, w_radps: Any, T_a_K: Any = None, T_b_K: Any = None) -> Any:
        """State vector from its parts (CasADi if any part is symbolic, else NumPy).

        For the thermal layout T_a_K and T_b_K are required (scalars broadcast to n pairs).
        """
        parts = [q, w_radps]
        if self.thermal:
            if T_a_K is None or T_b_K is None:
                raise InputError("StateLayout.pack: the thermal state needs T_a_K and T_b_K")
            parts += [T_a_K, T_b_K]
        if any(isinstance(p, _CASADI) for p in parts):
            return ca.vertcat(*parts)
        x = np.empty(self.nx)
        x[self.q] = q
        x[self.w] = w_radps
        if self.thermal:
            x[self.T_a] = T_a_K
            x[self.T_b] = T_b_K
        return x

    def with_attitude(self, x: np.ndarray, q: Any) -> np.ndarray:
        """Copy of x with another attitude quaternion."""
        y = np.array(x, dtype=float)
        y[..., self.q] = q
        return y

    def with_rate(self, x: np.ndarray, w_radps: Any) -> np.ndarray:
        """Copy of x with another body rate, rad/s."""
        y = np.array(x, dtype=float)
        y[..., self.w] = w_radps
        return y

    def with_temperatures(self, x: np.ndarray, T_a_K: Any, T_b_K: Any) -> np.ndarray:
        """Copy of x with other vane temperatures, K."""
        y = np.array(x, dtype=float)
        y[..., self.T_a] = T_a_K
        y[..., self.T_b] = T_b_K
        return y

    def normalised(self, x: np.ndarray) -> np.ndarray:
        """Copy of x with its quaternion scaled to unit norm."""
        y = np.array(x, dtype=float)
        q = y[..., self.q]
        y[..., self.q] = q / np.linalg.norm(q, axis=-1, keepdims=True)
        return y


@dataclass(frozen=True)
class ControlLayout:
    """Layout of the control vector: ``"pair"``, ``"ted"`` or ``"torque"`` (ideal actuator)."""

    n_pairs: int
    kind: str = "pair"

    def __post_init__(self) -> None:
        if self.kind not in ("pair", "ted", "torque"):
            raise InputError(
                f"ControlLayout: kind must be 'pair', 'ted' or 'torque', got {self.kind!r}"
            )

    @property
    def nu(self) -> int:
        """Length of the control vector."""
        return {"pair": self.n_pairs, "ted": 2 * self.n_pairs, "torque": 3}[self.kind]

    def ted_currents_A(self, u: Any) -> tuple[Any, Any]:
        """Currents (I_a, I_b) of the two TEDs of every pair, A."""
        if self.kind == "pair":
            return u, -u
        if self.kind == "ted":
            n = self.n_pairs
            return _take(u, slice(0, n)), _take(u, slice(n, 2 * n))
        raise InputError("the ideal actuator's controls are torques, not TED currents")

    def column_names(self) -> list[str]:
        """Names with units of the controls, for CSV headers: I_00_A, ... (pair current, A:
        I_a = +i, I_b = -i), Ia_00_A, ..., Ib_00_A, ... (one per TED) or tau_x_Nm, ..."""
        n = self.n_pairs
        if self.kind == "pair":
            return [f"I_{pair_tag(i, n)}_A" for i in range(n)]
        if self.kind == "ted":
            return [f"Ia_{pair_tag(i, n)}_A" for i in range(n)] + [
                f"Ib_{pair_tag(i, n)}_A" for i in range(n)
            ]
        return ["tau_x_Nm", "tau_y_Nm", "tau_z_Nm"]
