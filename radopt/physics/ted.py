"""Thermoelectric device (TED) equations, one module of many couples lumped.

Sign convention: current I > 0 heats the vane (vane is the TED's hot side); T_v vane
temperature, T_s sink (structure) temperature; S Seebeck coefficient (V/K), R electrical
resistance (Ohm), K thermal conductance (W/K). Standard TED equations (e.g. Rowe,
*CRC Handbook of Thermoelectrics*, 1995, ch. 11):

- heat into the vane: ``Q = S I T_v + R I^2 / 2 - K (T_v - T_s)``
- electrical power: ``P = S I (T_v - T_s) + R I^2``
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from radopt.physics import _backend as bk
from radopt.settings import Settings, setting


@dataclass(frozen=True)
class TedParams(Settings):
    """Parameters of one TED (defaults: a 17-couple module of the QC-17-1.0-2.5AS class).

    The `ted = { ... }` table of a spacecraft file; checked on construction (CasADi symbols,
    the design optimiser's, are not).
    """

    TABLE: ClassVar[str] = "ted"
    DISPERSIBLE: ClassVar[bool] = False

    seebeck_V_per_K: float = setting(6.3e-3, "TED Seebeck coefficient", "V/K", lo=1e-6, hi=1.0)
    resistance_ohm: float = setting(0.52, "TED electrical resistance", "Ohm", lo=1e-4, hi=1e3)
    conductance_W_per_K: float = setting(0.027, "TED thermal conductance", "W/K", lo=1e-5, hi=10.0)
    current_max_A: float = setting(2.8, "TED current rating", "A", lo=1e-4, hi=100.0)


def ted_heat_into_vane_W(
    ted: TedParams, I_A: Any, T_vane_K: Any, T_sink_K: Any, conductance_scale: Any = 1.0
) -> Any:
    """Heat the TED delivers to the vane, W: ``S I T_v + R I^2/2 - K (T_v - T_s)``.

    conductance_scale multiplies K (a plant-mismatch parameter; may be a CasADi symbol).
    """
    S, R = ted.seebeck_V_per_K, ted.resistance_ohm
    K = conductance_scale * ted.conductance_W_per_K
    return bk.as_output(S * I_A * T_vane_K + 0.5 * R * I_A**2 - K * (T_vane_K - T_sink_K))


def ted_power_W(ted: TedParams, I_A: Any, T_vane_K: Any, T_sink_K: Any) -> Any:
    """Electrical power drawn by the TED, W: ``S I (T_v - T_s) + R I^2``."""
    S, R = ted.seebeck_V_per_K, ted.resistance_ohm
    return bk.as_output(S * I_A * (T_vane_K - T_sink_K) + R * I_A**2)


def ted_current_root(
    ted: Any, Q_W: Any, T_vane_K: Any, T_sink_K: Any, disc_floor_ratio: float = 0.0
) -> tuple[Any, Any]:
    """(current A, discriminant ratio) delivering heat Q_W to a vane at T_vane_K (any backend).

    Root of ``R/2 I^2 + S T_v I - (Q + K (T_v - T_s)) = 0`` nearest zero, in the stable form
    ``I = 2 c / (S T_v + sqrt((S T_v)^2 + 2 R c))`` with c = Q + K (T_v - T_s). The ratio
    ``((S T_v)^2 + 2 R c) / (S T_v)^2`` is below 0 when the TED cannot pump Q; the square
    root is taken of the discriminant floored at disc_floor_ratio (S T_v)^2, so an optimiser
    can carry the ratio as a constraint without NaN.
    """
    S, R, K = ted.seebeck_V_per_K, ted.resistance_ohm, ted.conductance_W_per_K
    c = Q_W + K * (T_vane_K - T_sink_K)
    b = S * T_vane_K
    disc = b**2 + 2.0 * R * c
    floor = disc_floor_ratio * b**2
    floored = bk.fmax(disc, floor)
    return bk.as_output(2.0 * c / (b + bk.sqrt(floored))), bk.as_output(disc / b**2)


def ted_current_for_heat_A(ted: TedParams, Q_W: Any, T_vane_K: Any, T_sink_K: Any) -> Any:
    """Current that delivers heat Q_W to a vane held at T_vane_K, A (NumPy).

    ted_current_root; raises ValueError when no real root exists (the TED cannot pump that
    much heat out).
    """
    I, ratio = ted_current_root(
        ted, np.asarray(Q_W, dtype=float), np.asarray(T_vane_K, dtype=float), T_sink_K
    )
    if np.any(np.asarray(ratio) < 0):
        raise ValueError(
            "TED cannot remove the requested heat: discriminant ratio "
            f"{np.min(ratio):.3g} < 0 (min)"
        )
    return I
