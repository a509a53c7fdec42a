"""Lumped thermal parameters of each vane pair, and the steady-state TED power to hold a dT.

Each vane exchanges heat with its partner across the gap (rarefied-gas conduction plus
radiation between the facing surfaces) and with the chamber wall at the sink temperature
(radiation from its back face). Radiation is linearised about the sink temperature,
``G = 4 sigma T^3 eps A``, adequate for |dT| of a few kelvin against ~293 K.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from radopt.physics.constants import STEFAN_BOLTZMANN_W_PER_M2_K4 as SIGMA
from radopt.physics.gas_conduction import gap_conductance_W_per_K
from radopt.physics.ted import TedParams, ted_current_for_heat_A, ted_power_W
from radopt.spacecraft.model import Spacecraft, VanePair


@dataclass(frozen=True)
class PairThermal:
    """Thermal network of one pair (SI): heat capacity of each vane, gap and wall conductances."""

    heat_capacity_J_per_K: float
    gap_gas_W_per_K: float
    gap_radiation_W_per_K: float
    wall_radiation_W_per_K: float
    ted: TedParams

    @property
    def gap_W_per_K(self) -> float:
        """Total vane-to-vane conductance, W/K."""
        return self.gap_gas_W_per_K + self.gap_radiation_W_per_K


def pair_thermal(pair: VanePair, T_K: float) -> PairThermal:
    """Thermal parameters of a pair at temperature T_K."""
    v = pair.vane
    eps = v.emissivity
    eps_gap = 0.0 if eps == 0 else 1.0 / (2.0 / eps - 1.0)  # two parallel grey plates
    lin = 4.0 * SIGMA * T_K**3
    return PairThermal(
        heat_capacity_J_per_K=v.heat_capacity_J_per_K,
        gap_gas_W_per_K=gap_conductance_W_per_K(
            pair.gas, pair.pressure_Pa, T_K, v.gap_m, v.area_m2
        ),
        gap_radiation_W_per_K=lin * eps_gap * v.area_m2,
        wall_radiation_W_per_K=lin * eps * v.area_m2,
        ted=pair.ted,
    )


def steady_pair_power_W(th: PairThermal, dT_K, T_sink_K: float) -> np.ndarray:
    """TED power to hold a pair at hot/cold = T_s +- dT/2 in steady state, W (true, nonlinear).

    Each vane's TED supplies its net heat loss ``G_gap dT + G_wall dT/2`` (hot vane; the cold
    vane's TED removes as much); the current comes from the TED heat equation and the power from
    ``S I (T_v - T_s) + R I^2`` (radopt.physics.ted). Symmetric in dT.
    """
    u = np.abs(np.asarray(dT_K, dtype=float))
    load = th.gap_W_per_K * u + th.wall_radiation_W_per_K * u / 2.0
    T_h, T_c = T_sink_K + u / 2.0, T_sink_K - u / 2.0
    I_h = ted_current_for_heat_A(th.ted, load, T_h, T_sink_K)
    I_c = ted_current_for_heat_A(th.ted, -load, T_c, T_sink_K)
    return np.asarray(
        ted_power_W(th.ted, I_h, T_h, T_sink_K) + ted_power_W(th.ted, I_c, T_c, T_sink_K)
    )


def steady_pair_current_A(th: PairThermal, dT_K, T_sink_K: float) -> np.ndarray:
    """Magnitude of the larger of the two TED currents needed to hold dT_K, A."""
    u = np.abs(np.asarray(dT_K, dtype=float))
    load = th.gap_W_per_K * u + th.wall_radiation_W_per_K * u / 2.0
    I_h = ted_current_for_heat_A(th.ted, load, T_sink_K + u / 2.0, T_sink_K)
    I_c = ted_current_for_heat_A(th.ted, -load, T_sink_K - u / 2.0, T_sink_K)
    return np.maximum(np.abs(I_h), np.abs(I_c))


def power_quadratic_bound_W_per_K2(th: PairThermal, dT_max_K: float, T_sink_K: float) -> float:
    """Smallest c with ``P(dT) <= c dT^2`` for all |dT| <= dT_max_K, W/K^2.

    The allocator's power constraint ``sum c_i u_i^2 <= P_max`` then never underestimates the
    true power; P(dT)/dT^2 is smooth and nearly constant, so a dense sample finds its maximum.
    """
    u = np.linspace(dT_max_K / 200.0, dT_max_K, 200)
    return float(np.max(steady_pair_power_W(th, u, T_sink_K) / u**2) * (1.0 + 1e-9))


def spacecraft_thermal(sc: Spacecraft) -> list[PairThermal]:
    """Thermal parameters of every pair at the sink temperature."""
    return [pair_thermal(p, sc.sink_temperature_K) for p in sc.pairs]


def power_coefficients_W_per_K2(sc: Spacecraft) -> np.ndarray:
    """(n,) quadratic power bounds c_i of every pair over the spacecraft's dT limit."""
    T = sc.sink_temperature_K
    return np.array(
        [power_quadratic_bound_W_per_K2(th, sc.limits.dT_max_K, T) for th in spacecraft_thermal(sc)]
    )


def total_steady_power_W(sc: Spacecraft, u_K: np.ndarray) -> float:
    """True steady-state TED power of the whole spacecraft holding pair differences u_K, W."""
    return steady_power_model(sc)(u_K)


def steady_power_model(sc: Spacecraft):
    """A fast callable u_K (n,) -> true total steady-state power, W (parameters precomputed)."""
    ths = spacecraft_thermal(sc)
    T = sc.sink_temperature_K
    G = np.array([th.gap_W_per_K + th.wall_radiation_W_per_K / 2.0 for th in ths])
    S = np.array([th.ted.seebeck_V_per_K for th in ths])
    R = np.array([th.ted.resistance_ohm for th in ths])
    K = np.array([th.ted.conductance_W_per_K for th in ths])
    # the TED functions only read these three attributes; arrays make them vectorised
    lumped = SimpleNamespace(seebeck_V_per_K=S, resistance_ohm=R, conductance_W_per_K=K)

    def total(u_K) -> float:
        u = np.abs(np.asarray(u_K, dtype=float))
        load = G * u
        T_h, T_c = T + u / 2.0, T - u / 2.0
        I_h = ted_current_for_heat_A(lumped, load, T_h, T)
        I_c = ted_current_for_heat_A(lumped, -load, T_c, T)
        return float(np.sum(ted_power_W(lumped, I_h, T_h, T) + ted_power_W(lumped, I_c, T_c, T)))

    return total
