"""The actuator faces' housings in orbit: one lumped thermal node per face of the box.

Each housing (heat capacity C, outer area A = the face's, solar absorptivity a_s, infrared
emissivity e) takes sunlight, the Earth's infrared and its albedo, radiates to space and
conducts (G) to the spacecraft's structure at the spacecraft file's sink temperature T_0
(Gilmore, *Spacecraft Thermal Control Handbook* vol. 1, 2nd ed. 2002, chapters 2 and 5):

    C dT/dt = a_s A S lit max(0, n . s) + e A q_IR F + a_s A S a F max(0, r_hat . s) lit_sub
              - e sigma A T^4 - G (T - T_0)

S = 1367 W/m^2 / d^2 (the SRP model's solar constant), q_IR = 237 W/m^2 and a = 0.30 the
Earth's mean outgoing infrared and albedo (Gilmore table 2.3), F = max(0, n . o) (R_E / r)^2
the view factor of a plate to the Earth's disc (exact while the plate sees the whole disc;
it misses the limb's share for plates nearly edge-on), lit_sub: the albedo only from a sunlit
sub-satellite point. Stepped per control interval in steps of at most 10 s, each the exact
solution of the balance linearised at its start (stable whatever the time constant). The
housing's temperature is the face's vanes' sink: it moves their TEDs' heat rejection and,
through the sealed chamber, the gas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from radopt.environment.orbit import R_EARTH_M

STEFAN_BOLTZMANN = 5.670374419e-8
"""sigma, W/(m^2 K^4) (CODATA 2018)."""

EARTH_IR_W_PER_M2 = 237.0
"""The Earth's mean outgoing infrared at the top of the atmosphere (Gilmore 2002 table 2.3)."""

EARTH_ALBEDO = 0.30
"""The Earth's mean Bond albedo (Gilmore 2002 table 2.3)."""

SUBSTEP_MAX_S = 10.0


@dataclass(frozen=True)
class HousingModel:
    """The faces' outward normals (6, 3) and areas (6,) m^2, and the node's properties."""

    normals_B: np.ndarray
    areas_m2: np.ndarray
    structure_K: float
    heat_capacity_J_per_K: float = 150.0
    absorptivity: float = 0.3
    emissivity: float = 0.8
    conductance_W_per_K: float = 0.2
    solar_W_per_m2: float = 1367.0
    earth_ir_W_per_m2: float = EARTH_IR_W_PER_M2
    albedo: float = EARTH_ALBEDO

    def absorbed_W(self, R_BI: np.ndarray, sun_I, lit: float, d_au: float, r_I) -> np.ndarray:
        """Heat absorbed by each face (6,), W: attitude R (body to inertial), the unit Sun
        direction, the lit share of its disc, the Sun's distance (AU), the position (m; zero:
        far from any planet)."""
        n_I = self.normals_B @ np.asarray(R_BI, float).T  # (6, 3) normals in ECI
        S = self.solar_W_per_m2 / d_au**2
        q = self.absorptivity * self.areas_m2 * S * lit * np.maximum(n_I @ sun_I, 0.0)
        r = float(np.linalg.norm(r_I))
        if r > 0:
            o = -np.asarray(r_I, float) / r
            F = np.maximum(n_I @ o, 0.0) * (R_EARTH_M / r) ** 2
            q = q + self.emissivity * self.areas_m2 * self.earth_ir_W_per_m2 * F
            sub_lit = max(0.0, float(-o @ sun_I))  # the Sun's height at the sub-point
            q = q + self.absorptivity * self.areas_m2 * S * self.albedo * F * sub_lit
        return q

    def rate_K_per_s(self, T_K: np.ndarray, absorbed_W: np.ndarray) -> np.ndarray:
        emitted = self.emissivity * STEFAN_BOLTZMANN * self.areas_m2 * T_K**4
        conducted = self.conductance_W_per_K * (T_K - self.structure_K)
        return (absorbed_W - emitted - conducted) / self.heat_capacity_J_per_K

    def step(self, T_K: np.ndarray, absorbed_W: np.ndarray, dt_s: float) -> np.ndarray:
        """T after dt_s with the absorbed heat held: steps of <= 10 s, each the exact
        solution of the balance linearised at its start, T + f / lam (1 - exp(-lam h)) with
        lam = (4 e sigma A T^3 + G) / C (stable at any step: it never overshoots the
        linearised equilibrium)."""
        n = max(1, int(np.ceil(dt_s / SUBSTEP_MAX_S - 1e-9)))
        h = dt_s / n
        T = np.asarray(T_K, float).copy()
        for _ in range(n):
            f = self.rate_K_per_s(T, absorbed_W)
            lam = (
                4.0 * self.emissivity * STEFAN_BOLTZMANN * self.areas_m2 * T**3
                + self.conductance_W_per_K
            ) / self.heat_capacity_J_per_K
            T = T + f * (-np.expm1(-lam * h)) / lam
        return T

    def equilibrium_K(self, absorbed_W: np.ndarray) -> np.ndarray:
        """The temperature each face settles at under a constant absorbed heat, K."""
        out = np.empty(len(self.areas_m2))
        for i, q in enumerate(absorbed_W):
            a, G = self.emissivity * STEFAN_BOLTZMANN * self.areas_m2[i], self.conductance_W_per_K

            def net(T, q=q, a=a, G=G):
                return q - a * T**4 - G * (T - self.structure_K)

            out[i] = brentq(net, 1.0, 2000.0, xtol=1e-10)
        return out
