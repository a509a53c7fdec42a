"""A vane-pair design point: gas, fill pressure, temperature and geometry, in one object."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from radopt.physics import _backend as bk
from radopt.physics import forces
from radopt.physics.gas import Gas
from radopt.physics.knudsen import knudsen_number
from radopt.physics.mean_free_path import mean_free_path_m


@dataclass(frozen=True)
class PairDesign:
    """One hot/cold vane pair in its chamber (SI units).

    Defaults are the paper's vane: l = 13 cm, w = 3 cm, d = 1 mm, x = beta = 0.5.
    """

    gas: Gas
    pressure_Pa: float
    T_gas_K: float = 293.15
    length_m: float = 0.13
    width_m: float = 0.03
    gap_m: float = 1e-3
    x: float = 0.5
    beta: float = 0.5

    def __post_init__(self) -> None:
        for name in ("pressure_Pa", "T_gas_K", "length_m", "width_m", "gap_m"):
            bk.require_positive(name, getattr(self, name))
        bk.require_in_range("x", self.x, 0.0, 1.0)
        bk.require_in_range("beta", self.beta, 0.0, 1.0)
        # Fail at construction, not at first use, if the shear geometry is degenerate.
        forces.effective_length_m(
            self.width_m, self.mean_free_path_m, self.gas.alpha, self.beta, name="width_m"
        )

    @property
    def mean_free_path_m(self) -> float:
        """Mean free path at the fill pressure and gas temperature, m."""
        return mean_free_path_m(self.gas, self.T_gas_K, self.pressure_Pa)

    @property
    def knudsen(self) -> float:
        """Knudsen number lambda / d."""
        return knudsen_number(self.mean_free_path_m, self.gap_m)

    @property
    def perimeter_m(self) -> float:
        """Vane perimeter P = 2 (l + w), m (paper eq. 3)."""
        return 2.0 * (self.length_m + self.width_m)

    def _kw(self) -> dict[str, Any]:
        return {
            "gap_m": self.gap_m,
            "mean_free_path_m": self.mean_free_path_m,
            "alpha": self.gas.alpha,
            "diameter_m": self.gas.diameter_m(self.T_gas_K),
        }

    def normal_force_N(self, dT_K: Any) -> Any:
        """Normal force of the pair at dT_K, N (eq. 1)."""
        return forces.normal_force_N(dT_K, perimeter_m=self.perimeter_m, **self._kw())

    def shear_force_N(self, dT_K: Any) -> Any:
        """Corrected shear force of the pair at dT_K, N (eqs. 8-11)."""
        return forces.shear_force_corrected_N(
            dT_K,
            length_m=self.length_m,
            width_m=self.width_m,
            x=self.x,
            beta=self.beta,
            **self._kw(),
        )

    def force_N(self, dT_K: Any) -> Any:
        """Net pair force F_N + F_S' at dT_K, N."""
        return bk.as_output(self.normal_force_N(dT_K) + self.shear_force_N(dT_K))

    @property
    def force_per_K_N(self) -> float:
        """Net pair force per kelvin of temperature difference, N/K."""
        return self.force_N(1.0)
