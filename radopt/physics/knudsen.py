"""Knudsen number and flow regime of the gas in a vane gap.

``Kn = lambda / d`` (paper eq. 4), d the gap / effective thickness. The paper (§4) treats
0.001 < Kn < 10 as the transitional regime in which the radiometric force exists; Selden et al.,
Phys. Rev. E 79, 041201 (2009), measured the force peaking near Kn ~ 0.1.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from radopt.errors import InputError
from radopt.physics import _backend as bk


class Regime(enum.Enum):
    """Gas flow regime by Knudsen number."""

    CONTINUUM_SLIP = "continuum/slip"
    TRANSITIONAL = "transitional"
    FREE_MOLECULAR = "free molecular"


@dataclass(frozen=True)
class RegimeBounds:
    """Knudsen numbers bounding the transitional regime (paper §4: 0.001 and 10)."""

    kn_low: float = 1e-3
    kn_high: float = 10.0

    def __post_init__(self) -> None:
        bk.require_positive("kn_low", self.kn_low)
        if not self.kn_high > self.kn_low:
            raise InputError(
                f"kn_high must exceed kn_low, got kn_low={self.kn_low!r}, kn_high={self.kn_high!r}"
            )


PAPER_BOUNDS = RegimeBounds()


def knudsen_number(mean_free_path_m: Any, gap_m: Any) -> Any:
    """Local Knudsen number ``lambda / d`` (dimensionless, paper eq. 4)."""
    bk.require_positive("mean_free_path_m", mean_free_path_m)
    bk.require_positive("gap_m", gap_m)
    return bk.as_output(mean_free_path_m / gap_m)


def classify_regime(kn: Any, bounds: RegimeBounds = PAPER_BOUNDS) -> Regime | np.ndarray:
    """Regime of a Knudsen number (a Regime), or an object array of Regimes for an array.

    Boundaries belong to the transitional regime: kn_low <= Kn <= kn_high.
    """
    arr = bk.numeric(kn)
    if arr is None:
        raise InputError("classify_regime needs numeric Knudsen numbers, not CasADi symbols")
    bk.require_positive("kn", arr)

    def one(k: float) -> Regime:
        if k < bounds.kn_low:
            return Regime.CONTINUUM_SLIP
        if k > bounds.kn_high:
            return Regime.FREE_MOLECULAR
        return Regime.TRANSITIONAL

    if arr.ndim == 0:
        return one(float(arr))
    out = np.empty(arr.shape, dtype=object)
    for idx, k in np.ndenumerate(arr):
        out[idx] = one(float(k))
    return out
