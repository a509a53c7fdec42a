"""Inner loop that drives each pair's TEDs to an allocated temperature difference.

Per pair: i = k_ff dT_cmd + K_p (dT_cmd - dT) + K_i sum(dT_cmd - dT) dt, with k_ff the
steady-state current per kelvin and K_p set for a closed-loop time constant tau_c from the
pair's thermal gain b = d(dT_dot)/di = 2 S T_s / C (both vanes, opposite currents).

Power guard (a hard limit over the whole interval, not only at the sample): a pair driven by
the antisymmetric command i draws ``S i dT + 2 R i^2``; dT moves while the current is held, so
the guard bounds ``sign(i) dT`` over the interval by the measured value plus the measurement
uncertainty plus what the current can add in one interval (``b_hi |i| dt``, losses only pull
dT back) and scales every current by one factor until that bound of the total is <= P_max.

dT guard (a hard limit too): holding i for the interval moves ``sign(i) dT`` by at most
``b_hi |i| h`` (the passive losses only pull dT back towards zero), so each pair's current is
capped at ``(dT_max - e - sign(i) dT_meas) / (b_hi h)``, with e the measurement uncertainty:
the true |dT| never passes dT_max, whatever the outer loop asks for (a PI overshoot took
|dT| 18 % over a 0.02 K limit on slew_settle).
"""

from __future__ import annotations

import numpy as np

from radopt.errors import InputError
from radopt.physics.vane_thermal import (
    TedArrays,
    pair_command_power_coefficients,
    power_limit_scale,
    ted_heat_gain_W_per_A,
)
from radopt.spacecraft.model import Spacecraft
from radopt.spacecraft.thermal import spacecraft_thermal, steady_pair_current_A

GAIN_MARGIN = 1.1
"""Safety factor on the thermal gain b in the guard's bound (vane temperatures above T_s)."""
LOSS_RATE_HI_PER_S = 0.1
"""Upper bound on the rate (1/s) at which the passive losses pull a reversed dT back to zero
(the pairs' dT time constants are 29-46 s; this allows 10 s)."""


class InnerLoop:
    """PI + feedforward dT tracking for all pairs (currents in A)."""

    def __init__(
        self,
        sc: Spacecraft,
        dt_s: float,
        tau_c_s: float = 3.0,
        current_max_A: float | None = None,  # A; None: the spacecraft's (sc.current_max_A)
        ki_fraction: float = 0.05,
        *,
        power_max_W: float | None = None,  # W; None: the spacecraft's (sc.limits.power_max_W)
        dT_max_K: float | None = None,  # K; None: the spacecraft's (sc.limits.dT_max_K)
        dT_uncertainty_K: float = 0.0,  # bound on |measured - true| dT the guard allows for
        horizon_s: float | None = None,  # how long a command may hold (default dt_s)
        measurement_age_s: float = 0.0,  # how old the measured temperatures may be
    ) -> None:
        ths = spacecraft_thermal(sc)
        T = sc.sink_temperature_K
        self.k_ff = np.array([float(steady_pair_current_A(th, 1e-3, T)) / 1e-3 for th in ths])
        self.teds = TedArrays.from_teds([th.ted for th in ths])
        C = np.array([th.heat_capacity_J_per_K for th in ths])
        # both vanes move, in opposite directions: d(dT_dot)/di = 2 (dQ/dI) / C
        b = 2.0 * ted_heat_gain_W_per_A(self.teds, T, T) / C
        self.b = b
        self.kp = 1.0 / (b * max(tau_c_s, dt_s))
        self.ki = ki_fraction * self.kp / dt_s
        self.dt = dt_s
        self.i_max = sc.current_max_A if current_max_A is None else float(current_max_A)
        self.integ = np.zeros(sc.n_pairs)
        self.T_s = T
        self.power_max_W = sc.limits.power_max_W if power_max_W is None else float(power_max_W)
        self.dT_max_K = sc.limits.dT_max_K if dT_max_K is None else float(dT_max_K)
        # a measurement measurement_age_s old may lag the truth by what i_max adds meanwhile
        self.dT_uncertainty_K = float(dT_uncertainty_K) + float(measurement_age_s) * float(
            np.max(GAIN_MARGIN * b * self.i_max)
        )
        self.horizon_s = dt_s if horizon_s is None else float(horizon_s)
        if self.dT_uncertainty_K >= self.dT_max_K:  # every cap would be 0: refuse, say why
            raise InputError(
                f"the inner loop's dT guard: what the measured dT may miss "
                f"({self.dT_uncertainty_K:.4g} K: the thermistors' allowance, 4 sqrt(2) "
                f"sensors.thermistors.sigma_K + quantisation_K, plus "
                f"{measurement_age_s:g} s of measurement age (sensors.delay_steps, "
                f"problem.command_latency_s) at the largest dT rate) is at least "
                f"limits.dT_max_K = {self.dT_max_K:g} K: no current could be commanded"
            )
        # dP/d(dT) per ampere of a pair: the Seebeck term of pair_command_power_coefficients
        self._seebeck = np.asarray(
            pair_command_power_coefficients(self.teds, 1.0, 0.0, 0.0)[0], dtype=float
        )
        self.last_scale = 1.0
        self.last_dT_capped = np.zeros(sc.n_pairs, dtype=bool)
        self._winding = np.zeros(sc.n_pairs, dtype=bool)

    def dT_cap_A(self, i_A: np.ndarray, dT_meas_K: np.ndarray) -> np.ndarray:
        """The largest |current| of each pair (A, in the direction of i_A) that cannot take the
        true |dT| past dT_max over the interval: (dT_max - e - sign(i) dT_meas) / (b_hi h)."""
        y0 = np.sign(i_A) * np.asarray(dT_meas_K, dtype=float)
        room = self.dT_max_K - self.dT_uncertainty_K - y0
        return np.maximum(room, 0.0) / (self.horizon_s * GAIN_MARGIN * self.b)

    def power_bound_coefficients(
        self, i_A: np.ndarray, Ta_K: np.ndarray, Tb_K: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lin, quad) with ``sum(lin i + quad i^2)`` an upper bound, for the currents s*i
        (0 <= s <= 1) held over the interval, on the true total power at any instant of it."""
        i = np.asarray(i_A, dtype=float)
        lin, quad = pair_command_power_coefficients(self.teds, Ta_K, Tb_K, self.T_s)
        lin, quad = np.asarray(lin, dtype=float), np.asarray(quad, dtype=float)
        sgn = np.sign(i)
        y0 = sgn * (np.asarray(Ta_K, dtype=float) - np.asarray(Tb_K, dtype=float))
        h = self.horizon_s
        # sign(i) dT stays below y0 + e + h (b_hi |i| + lambda_hi max(0, -y0))
        extra = self.dT_uncertainty_K + h * LOSS_RATE_HI_PER_S * np.maximum(0.0, -y0)
        lin_b = lin + sgn * self._seebeck * extra
        quad_b = quad + self._seebeck * h * GAIN_MARGIN * self.b
        return lin_b, quad_b

    def command(
        self,
        dT_cmd_K: np.ndarray,
        dT_meas_K: np.ndarray,
        Ta_K: np.ndarray | None = None,
        Tb_K: np.ndarray | None = None,
    ) -> np.ndarray:
        """Pair currents for the next interval, scaled down if they could draw more than P_max.

        The power guard uses the pair power of radopt.physics.vane_thermal (both TEDs,
        I_a = i, I_b = -i) at the measured vane temperatures, bounded over the interval (see
        the module docstring); ``last_scale`` is the factor it applied (1: inactive).
        """
        e = dT_cmd_K - dT_meas_K
        raw = self.k_ff * dT_cmd_K + self.kp * e + self.ki * (self.integ + e * self.dt)
        i = np.clip(raw, -self.i_max, self.i_max)
        cap = self.dT_cap_A(i, dT_meas_K)
        self.last_dT_capped = np.abs(i) > cap
        i = np.sign(i) * np.minimum(np.abs(i), cap)
        # anti-windup (conditional integration): a pair held below what it asks for (the
        # current limit or the dT cap) integrates only an error that unwinds the integrator
        held = (np.abs(raw) > self.i_max) | self.last_dT_capped
        self._winding = held & (np.sign(e) == np.sign(raw))
        self.last_scale = 1.0
        if Ta_K is not None:
            lin, quad = self.power_bound_coefficients(i, Ta_K, Tb_K)
            s = power_limit_scale(lin, quad, i, self.power_max_W)
            if s < 1.0:
                self.last_scale = s * (1 - 1e-6)
                return i * self.last_scale  # saturated: no integration (anti-windup)
        self.integ += np.where(self._winding, 0.0, e * self.dt)
        return i
