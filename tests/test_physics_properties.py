"""Invariants of the force model: linearity, odd symmetry, scaling, backend agreement."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from radopt.physics import (
    GAS_NAMES,
    PairDesign,
    Regime,
    RegimeBounds,
    classify_regime,
    get_gas,
    knudsen_number,
    mean_free_path_m,
    normal_force_N,
    pair_force_N,
    shear_force_corrected_N,
)

KW = dict(
    length_m=0.13, width_m=0.03, gap_m=1e-3, mean_free_path_m=1e-3, alpha=0.51, diameter_m=260e-12
)
dts = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(a=dts, b=dts, c=st.floats(-3.0, 3.0))
def test_linear_in_dT(a, b, c):
    lhs = pair_force_N(a + c * b, **KW)
    rhs = pair_force_N(a, **KW) + c * pair_force_N(b, **KW)
    assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-20)


@settings(max_examples=60, deadline=None)
@given(a=dts)
def test_odd_in_dT(a):
    assert pair_force_N(-a, **KW) == pytest.approx(-pair_force_N(a, **KW), rel=1e-12, abs=0)


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(0.2, 5.0))
def test_force_scales_as_inverse_diameter_squared(scale):
    f1 = pair_force_N(1.0, **KW)
    f2 = pair_force_N(1.0, **dict(KW, diameter_m=KW["diameter_m"] * scale))
    assert f2 / f1 == pytest.approx(scale**-2, rel=1e-10)


def test_normal_force_scales_with_perimeter():
    kw = dict(gap_m=1e-3, mean_free_path_m=1e-3, alpha=0.8, diameter_m=3e-10)
    assert normal_force_N(1.0, perimeter_m=0.64, **kw) == pytest.approx(
        2 * normal_force_N(1.0, perimeter_m=0.32, **kw), rel=1e-14
    )


def test_shear_force_linear_in_effective_perimeter():
    # F_S' is proportional to l' + w': adding 0.1 m to l adds exactly 0.1 m to l' + w'.
    kw = dict(KW)
    lam, a = kw["mean_free_path_m"], kw["alpha"]
    lw0 = (0.13 + 0.03) - 2 * 0.5 * lam * (2 - a) / a
    f0 = shear_force_corrected_N(1.0, **kw)
    f1 = shear_force_corrected_N(1.0, **dict(kw, length_m=0.23))
    assert f1 / f0 == pytest.approx((lw0 + 0.1) / lw0, rel=1e-12)


def test_numpy_broadcasting():
    dT = np.linspace(-1, 1, 7)[:, None]
    lam = np.array([5e-4, 1e-3, 2e-3])[None, :]
    f = pair_force_N(dT, **dict(KW, mean_free_path_m=lam))
    assert f.shape == (7, 3)
    assert f[3, 1] == 0.0
    assert f[6, 1] == pytest.approx(pair_force_N(1.0, **KW), rel=1e-14)


@pytest.mark.parametrize("symtype", [ca.SX, ca.MX])
def test_casadi_matches_numpy(symtype):
    dT = symtype.sym("dT")
    lam = symtype.sym("lam")
    alpha = symtype.sym("alpha")
    expr = pair_force_N(dT, **dict(KW, mean_free_path_m=lam, alpha=alpha))
    fun = ca.Function("f", [dT, lam, alpha], [expr])
    rng = np.random.default_rng(0)
    for _ in range(20):
        d, la, al = rng.uniform(-2, 2), rng.uniform(2e-4, 3e-3), rng.uniform(0.3, 1.0)
        ref = pair_force_N(d, **dict(KW, mean_free_path_m=la, alpha=al))
        assert float(fun(d, la, al)) == pytest.approx(ref, rel=1e-12, abs=1e-22)


def test_casadi_gradient_is_force_per_kelvin():
    dT = ca.SX.sym("dT")
    g = ca.Function("g", [dT], [ca.gradient(pair_force_N(dT, **KW), dT)])
    assert float(g(0.7)) == pytest.approx(pair_force_N(1.0, **KW), rel=1e-12)


def test_mean_free_path_casadi_matches_numpy():
    for name in GAS_NAMES:
        for preset in ("paper", "vhs"):
            gas = get_gas(name, preset)
            T, p = ca.SX.sym("T"), ca.SX.sym("p")
            f = ca.Function("lam", [T, p], [mean_free_path_m(gas, T, p)])
            assert float(f(310.0, 8.0)) == pytest.approx(
                mean_free_path_m(gas, 310.0, 8.0), rel=1e-13
            )


def test_regime_boundaries():
    b = RegimeBounds()
    assert classify_regime(0.000999) is Regime.CONTINUUM_SLIP
    assert classify_regime(0.001) is Regime.TRANSITIONAL
    assert classify_regime(1.0) is Regime.TRANSITIONAL
    assert classify_regime(10.0) is Regime.TRANSITIONAL
    assert classify_regime(10.0001) is Regime.FREE_MOLECULAR
    arr = classify_regime(np.array([1e-4, 0.1, 100.0]), b)
    assert list(arr) == [Regime.CONTINUUM_SLIP, Regime.TRANSITIONAL, Regime.FREE_MOLECULAR]
    tight = RegimeBounds(0.05, 2.0)
    assert classify_regime(0.01, tight) is Regime.CONTINUUM_SLIP


def test_paper_design_point_is_transitional_at_kn_one():
    for name in GAS_NAMES:
        gas = get_gas(name)
        pd = PairDesign(gas, gas.paper_pressure_Pa)
        kn = knudsen_number(pd.mean_free_path_m, pd.gap_m)
        assert abs(kn - 1.0) < 0.006
        assert classify_regime(kn) is Regime.TRANSITIONAL


def test_argon_presets_differ_by_diameter():
    # paper 348 pm vs kinetic 340 pm: force ratio (348/340)^2 = 1.047612 at equal alpha, lambda
    a_p, a_k = get_gas("Ar", "paper"), get_gas("Ar", "kinetic")
    kw = dict(KW, alpha=0.83)
    fp = pair_force_N(1.0, **dict(kw, diameter_m=a_p.diameter_m(293.15)))
    fk = pair_force_N(1.0, **dict(kw, diameter_m=a_k.diameter_m(293.15)))
    assert fk / fp == pytest.approx((348 / 340) ** 2, rel=1e-12)
