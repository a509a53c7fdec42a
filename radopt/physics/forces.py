"""Radiometric force on one hot/cold vane pair (paper eqs. 1-12, Scandurra's BGK model).

Symbols: dT pair temperature difference (hot minus cold, K), d gap / effective thickness (m),
lambda mean free path (m), l and w vane length and width (m), P = 2(l + w) perimeter (m),
alpha accommodation coefficient, d_m molecular diameter (m), x and beta the paper's empirical
shear corrections. All forces are in N, linear in dT and odd in dT.
"""

from __future__ import annotations

import math
from typing import Any

from radopt.errors import InputError
from radopt.physics import _backend as bk
from radopt.physics.constants import BOLTZMANN_J_PER_K

_PHI_COEFF = 15.0 / (32.0 * math.sqrt(2.0) * math.pi)


def phi_N_per_K_m(diameter_m: Any) -> Any:
    """Force constant ``phi = 15/(32 sqrt(2) pi) k / d_m**2`` in N/(K m) (paper eq. 5)."""
    bk.require_positive("diameter_m", diameter_m)
    return bk.as_output(_PHI_COEFF * BOLTZMANN_J_PER_K / diameter_m**2)


def _check_common(alpha: Any, gap_m: Any, mean_free_path_m: Any, diameter_m: Any) -> None:
    bk.require_in_range("alpha", alpha, 0.0, 1.0, lo_open=True)
    bk.require_positive("gap_m", gap_m)
    bk.require_positive("mean_free_path_m", mean_free_path_m)
    bk.require_positive("diameter_m", diameter_m)


def normal_force_N(
    dT_K: Any, *, gap_m: Any, mean_free_path_m: Any, perimeter_m: Any, alpha: Any, diameter_m: Any
) -> Any:
    """Normal (pressure) force, N: ``(2 - alpha) phi (dT/d) lambda P`` (paper eq. 1)."""
    bk.require_finite("dT_K", dT_K)
    _check_common(alpha, gap_m, mean_free_path_m, diameter_m)
    bk.require_positive("perimeter_m", perimeter_m)
    phi = phi_N_per_K_m(diameter_m)
    return bk.as_output((2.0 - alpha) * phi * (dT_K / gap_m) * mean_free_path_m * perimeter_m)


def shear_force_uncorrected_N(
    dT_K: Any, *, gap_m: Any, mean_free_path_m: Any, perimeter_m: Any, alpha: Any, diameter_m: Any
) -> Any:
    """Thermal-creep (shear) force without area corrections, N (paper eq. 2).

    ``15/(64 sqrt(2) pi) k/d_m^2 alpha (dT/lambda) d P = (phi/2) alpha dT d P / lambda``.
    """
    bk.require_finite("dT_K", dT_K)
    _check_common(alpha, gap_m, mean_free_path_m, diameter_m)
    bk.require_positive("perimeter_m", perimeter_m)
    phi = phi_N_per_K_m(diameter_m)
    return bk.as_output(0.5 * phi * alpha * (dT_K / mean_free_path_m) * gap_m * perimeter_m)


def effective_length_m(
    length_m: Any, mean_free_path_m: Any, alpha: Any, beta: Any, *, name: str = "length_m"
) -> Any:
    """Effective vane length (or width), m: ``l' = l - beta lambda (2 - alpha)/alpha`` (eqs. 9-10).

    Raises InputError if the result is <= 0: the shear model has no meaning there and would
    otherwise return a force of the wrong sign.
    """
    bk.require_positive(name, length_m)
    bk.require_in_range("beta", beta, 0.0, 1.0)
    out = length_m - beta * mean_free_path_m * (2.0 - alpha) / alpha
    arr = bk.numeric(out)
    if arr is not None and not (arr > 0).all():
        raise InputError(
            f"effective {name} l' = l - beta*lambda*(2-alpha)/alpha is <= 0 "
            f"(min {arr.min():.4g} m): the mean free path is too long for this vane; "
            "lower Kn (raise the pressure) or use a larger vane"
        )
    return bk.as_output(out)


def gradient_width_m(gap_m: Any, mean_free_path_m: Any, alpha: Any) -> Any:
    """Effective gradient width in the gas, m: ``d + 2 lambda (2 - alpha)/alpha`` (eq. 11)."""
    return bk.as_output(gap_m + 2.0 * mean_free_path_m * (2.0 - alpha) / alpha)


def shear_force_corrected_N(
    dT_K: Any,
    *,
    length_m: Any,
    width_m: Any,
    gap_m: Any,
    mean_free_path_m: Any,
    alpha: Any,
    diameter_m: Any,
    x: Any = 0.5,
    beta: Any = 0.5,
) -> Any:
    """Shear force with effective-area corrections, N (paper eqs. 8-11).

    ``F_S' = x phi alpha dT (l' + w') min(d / W_grad, 1)``.
    """
    bk.require_finite("dT_K", dT_K)
    _check_common(alpha, gap_m, mean_free_path_m, diameter_m)
    bk.require_in_range("x", x, 0.0, 1.0)
    lp = effective_length_m(length_m, mean_free_path_m, alpha, beta, name="length_m")
    wp = effective_length_m(width_m, mean_free_path_m, alpha, beta, name="width_m")
    w_grad = gradient_width_m(gap_m, mean_free_path_m, alpha)
    phi = phi_N_per_K_m(diameter_m)
    return bk.as_output(x * phi * alpha * dT_K * (lp + wp) * bk.fmin(gap_m / w_grad, 1.0))


def pair_force_N(
    dT_K: Any,
    *,
    length_m: Any,
    width_m: Any,
    gap_m: Any,
    mean_free_path_m: Any,
    alpha: Any,
    diameter_m: Any,
    x: Any = 0.5,
    beta: Any = 0.5,
) -> Any:
    """Net force of one hot/cold pair, N: ``F_N + F_S'`` (eq. 12 with N = 1)."""
    bk.require_positive("length_m", length_m)
    bk.require_positive("width_m", width_m)
    perimeter = 2.0 * (length_m + width_m)
    fn = normal_force_N(
        dT_K,
        gap_m=gap_m,
        mean_free_path_m=mean_free_path_m,
        perimeter_m=perimeter,
        alpha=alpha,
        diameter_m=diameter_m,
    )
    fs = shear_force_corrected_N(
        dT_K,
        length_m=length_m,
        width_m=width_m,
        gap_m=gap_m,
        mean_free_path_m=mean_free_path_m,
        alpha=alpha,
        diameter_m=diameter_m,
        x=x,
        beta=beta,
    )
    return bk.as_output(fn + fs)


def actuator_force_N(dT_K: Any, *, n_pairs: int, **pair_kwargs: Any) -> Any:
    """Net force of an actuator of n_pairs identical pairs at the same dT, N (paper eq. 12)."""
    if isinstance(n_pairs, bool) or not isinstance(n_pairs, int) or n_pairs < 1:
        raise InputError(f"n_pairs must be a positive integer, got {n_pairs!r}")
    return bk.as_output(n_pairs * pair_force_N(dT_K, **pair_kwargs))


def force_per_kelvin_N_per_K(**pair_kwargs: Any) -> Any:
    """Force of one pair per kelvin of pair temperature difference, N/K (F is linear in dT)."""
    return pair_force_N(1.0, **pair_kwargs)


def total_force_eq6_N(
    dT_K: Any, *, perimeter_m: Any, knudsen: Any, alpha: Any, diameter_m: Any
) -> Any:
    """The paper's simpler total, N: ``phi dT P [2 + alpha (1/(2 Kn) - 1)]`` (eq. 6).

    Note: eqs. (1) + (2) give ``phi dT P [(2 - alpha) Kn + alpha/(2 Kn)]``; the two agree only
    at Kn = 1, the paper's design point. Kept for comparison, not used by the models.
    """
    bk.require_finite("dT_K", dT_K)
    bk.require_in_range("alpha", alpha, 0.0, 1.0, lo_open=True)
    bk.require_positive("perimeter_m", perimeter_m)
    bk.require_positive("knudsen", knudsen)
    phi = phi_N_per_K_m(diameter_m)
    return bk.as_output(phi * dT_K * perimeter_m * (2.0 + alpha * (1.0 / (2.0 * knudsen) - 1.0)))
