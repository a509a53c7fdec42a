"""Bad input gets a clear error naming the argument and the value."""

import numpy as np
import pytest

from radopt.errors import InputError
from radopt.physics import (
    PairDesign,
    effective_length_m,
    get_gas,
    mean_free_path_hard_sphere_m,
    normal_force_N,
    pair_force_N,
)

KW = dict(
    length_m=0.13, width_m=0.03, gap_m=1e-3, mean_free_path_m=1e-3, alpha=0.51, diameter_m=260e-12
)


def test_unknown_gas_lists_presets():
    with pytest.raises(InputError, match=r"unknown gas 'Xe'.*He/paper.*N2/vhs"):
        get_gas("Xe")
    with pytest.raises(InputError, match="preset 'nist'"):
        get_gas("He", "nist")
    assert get_gas("Ar/kinetic").diameter_ref_m == 340e-12


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(T_K=-1.0, p_Pa=1.0, diameter_m=3e-10), r"T_K must be > 0, got -1.0"),
        (dict(T_K=300.0, p_Pa=0.0, diameter_m=3e-10), r"p_Pa must be > 0, got 0.0"),
        (dict(T_K=300.0, p_Pa=1.0, diameter_m=-3e-10), r"diameter_m must be > 0"),
        (dict(T_K=np.nan, p_Pa=1.0, diameter_m=3e-10), r"T_K must be finite"),
    ],
)
def test_non_positive_inputs(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        mean_free_path_hard_sphere_m(**kwargs)


@pytest.mark.parametrize("alpha", [0.0, -0.1, 1.01])
def test_alpha_range(alpha):
    with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\]"):
        pair_force_N(1.0, **dict(KW, alpha=alpha))


@pytest.mark.parametrize("name, value", [("x", 1.5), ("beta", -0.2)])
def test_corrections_range(name, value):
    with pytest.raises(ValueError, match=rf"{name} must be in \[0, 1\]"):
        pair_force_N(1.0, **dict(KW, **{name: value}))


def test_negative_geometry():
    with pytest.raises(ValueError, match="length_m must be > 0"):
        pair_force_N(1.0, **dict(KW, length_m=-0.1))
    with pytest.raises(ValueError, match="perimeter_m must be > 0"):
        normal_force_N(
            1.0, gap_m=1e-3, mean_free_path_m=1e-3, perimeter_m=0.0, alpha=0.5, diameter_m=3e-10
        )


def test_effective_width_non_positive_is_an_error_not_a_negative_force():
    # w' = 0.03 - 0.5 * lambda * (2 - 0.51)/0.51 <= 0 when lambda >= 0.03/1.460784 = 20.5 mm
    with pytest.raises(InputError, match=r"effective width_m .* <= 0"):
        effective_length_m(0.03, 0.021, 0.51, 0.5, name="width_m")
    with pytest.raises(InputError, match="effective width_m"):
        pair_force_N(1.0, **dict(KW, mean_free_path_m=0.05))
    with pytest.raises(InputError, match="effective width_m"):
        PairDesign(get_gas("He"), 0.5)  # lambda = 27 mm at 0.5 Pa


def test_nan_dT_rejected():
    with pytest.raises(ValueError, match="dT_K must be finite"):
        pair_force_N(float("nan"), **KW)
