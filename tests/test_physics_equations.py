"""Hand-computed values for each equation of the force model (arithmetic in the comments)."""

import pytest

from radopt.physics import (
    PairDesign,
    effective_length_m,
    get_gas,
    gradient_width_m,
    knudsen_number,
    mean_free_path_hard_sphere_m,
    mean_free_path_vhs_m,
    normal_force_N,
    phi_N_per_K_m,
    pressure_for_mean_free_path_Pa,
    shear_force_corrected_N,
    shear_force_uncorrected_N,
    total_force_eq6_N,
)

D_HE = 260e-12


def test_phi_helium():
    # phi = 15/(32*sqrt(2)*pi) * k / d^2
    #     = 0.1055058 * 1.380649e-23 / 6.76e-20 = 0.1055058 * 2.042380e-4 = 2.154830e-5 N/(K m)
    assert phi_N_per_K_m(D_HE) == pytest.approx(2.154830e-5, rel=1e-6)


def test_mean_free_path_design_check():
    # k T = 1.380649e-23 * 293.15 = 4.04737e-21 J
    # sqrt(2) pi d^2 p = 1.414214 * 3.141593 * 6.76e-20 * 13.52 = 4.06056e-18
    # lambda = 4.04737e-21 / 4.06056e-18 = 9.9675e-4 m  (DESIGN.md: 0.997 mm)
    lam = mean_free_path_hard_sphere_m(293.15, 13.52, D_HE)
    assert lam == pytest.approx(9.9675e-4, rel=1e-4)


def test_pressure_for_1mm_matches_table1_within_1pct():
    # p = kT / (sqrt(2) pi d^2 lambda): He 13.476, Ar 7.522, N2 6.876 Pa vs 13.52, 7.56, 6.87
    for name, p_paper in (("He", 13.52), ("Ar", 7.56), ("N2", 6.87)):
        p = pressure_for_mean_free_path_Pa(get_gas(name), 293.15, 1e-3)
        assert abs(p - p_paper) / p_paper < 0.01
    assert pressure_for_mean_free_path_Pa(get_gas("He"), 293.15, 1e-3) == pytest.approx(
        13.476, rel=1e-4
    )


def test_vhs_reduces_to_hard_sphere_at_reference_temperature():
    # At T = T_ref the factor (T_ref/T)^(omega-1/2) is 1 for any omega.
    hs = mean_free_path_hard_sphere_m(273.0, 10.0, 233e-12)
    assert mean_free_path_vhs_m(273.0, 10.0, 233e-12, 0.66, 273.0) == pytest.approx(hs, rel=1e-14)


def test_vhs_temperature_law():
    # lambda ~ T * (T/T_ref)^(omega-1/2) at fixed p: doubling T from 273 K with omega = 0.81
    # multiplies lambda by 2 * 2^0.31 = 2 * exp(0.31 * 0.693147) = 2 * 1.239708 = 2.479415
    a = mean_free_path_vhs_m(273.0, 5.0, 417e-12, 0.81)
    b = mean_free_path_vhs_m(546.0, 5.0, 417e-12, 0.81)
    assert b / a == pytest.approx(2.479415, rel=1e-6)


def test_knudsen():
    assert knudsen_number(1e-3, 1e-3) == 1.0
    assert knudsen_number(2e-6, 1e-3) == pytest.approx(2e-3)


def test_normal_force_helium_per_kelvin():
    # F_N = (2 - alpha) phi (dT/d) lambda P with d = lambda = 1 mm, P = 2(0.13 + 0.03) = 0.32 m
    #     = 1.49 * 2.154830e-5 * 1 * 0.32 = 1.027423e-5 N  (DESIGN.md: 1.027e-5 N)
    f = normal_force_N(
        1.0, gap_m=1e-3, mean_free_path_m=1e-3, perimeter_m=0.32, alpha=0.51, diameter_m=D_HE
    )
    assert f == pytest.approx(1.027423e-5, rel=1e-5)


def test_effective_length_and_gradient_width():
    # (2 - 0.51)/0.51 = 2.921569; beta*lambda*that = 0.5e-3 * 2.921569 = 1.460784e-3 m
    # l' = 0.13 - 1.460784e-3 = 0.1285392 m; W_grad = 1e-3 + 2e-3 * 2.921569 = 6.843137e-3 m
    assert effective_length_m(0.13, 1e-3, 0.51, 0.5) == pytest.approx(0.1285392, rel=1e-6)
    assert gradient_width_m(1e-3, 1e-3, 0.51) == pytest.approx(6.843137e-3, rel=1e-6)


def test_shear_force_corrected_helium():
    # l' + w' = 0.1285392 + 0.0285392 = 0.1570784 m; d/W_grad = 1/6.843137 = 0.1461318
    # F_S' = 0.5 * 2.154830e-5 * 0.51 * 0.1570784 * 0.1461318 = 1.261288e-7 N (DESIGN: 1.26e-7)
    f = shear_force_corrected_N(
        1.0,
        length_m=0.13,
        width_m=0.03,
        gap_m=1e-3,
        mean_free_path_m=1e-3,
        alpha=0.51,
        diameter_m=D_HE,
    )
    assert f == pytest.approx(1.261288e-7, rel=1e-5)


def test_shear_uncorrected_and_eq6_agree_with_eq1_plus_eq2_at_kn_1():
    # At Kn = 1: eq.(1)+(2) = phi dT P [(2 - a) + a/2] and eq.(6) = phi dT P [2 + a(1/2 - 1)]
    kw = dict(gap_m=1e-3, mean_free_path_m=1e-3, perimeter_m=0.32, alpha=0.83, diameter_m=348e-12)
    fn = normal_force_N(0.3, **kw)
    fs = shear_force_uncorrected_N(0.3, **kw)
    e6 = total_force_eq6_N(0.3, perimeter_m=0.32, knudsen=1.0, alpha=0.83, diameter_m=348e-12)
    assert fn + fs == pytest.approx(e6, rel=1e-12)
    # ... and disagree elsewhere, e.g. Kn = 2: (2-a)*2 + a/4 = 2.5475 vs 2 + a*(1/4 - 1) = 1.3775
    kw2 = dict(kw, mean_free_path_m=2e-3)
    s = normal_force_N(1.0, **kw2) + shear_force_uncorrected_N(1.0, **kw2)
    e6b = total_force_eq6_N(1.0, perimeter_m=0.32, knudsen=2.0, alpha=0.83, diameter_m=348e-12)
    assert s / e6b == pytest.approx(2.5475 / 1.3775, rel=1e-12)


@pytest.mark.parametrize(
    "name, fn_expected, fs_expected",
    # DESIGN.md worked numbers at d = lambda = 1 mm (force per kelvin, one pair)
    [("He", 1.027e-5, 1.26e-7), ("Ar", 4.50e-6, 2.07e-7), ("N2", 4.26e-6, 1.69e-7)],
)
def test_design_worked_numbers(name, fn_expected, fs_expected):
    gas = get_gas(name)
    kw = dict(gap_m=1e-3, mean_free_path_m=1e-3, alpha=gas.alpha, diameter_m=gas.diameter_ref_m)
    fn = normal_force_N(1.0, perimeter_m=0.32, **kw)
    fs = shear_force_corrected_N(1.0, length_m=0.13, width_m=0.03, **kw)
    assert fn == pytest.approx(fn_expected, rel=5e-3)
    assert fs == pytest.approx(fs_expected, rel=1e-2)


def test_gradient_width_at_full_accommodation():
    # eq. (11) at alpha = 1: W_grad = d + 2 lambda (2 - 1)/1 = 1e-3 + 2e-9 m. Since W_grad >= d
    # for any alpha in (0, 1], the min(d / W_grad, 1) of eq. (8) never clips in practice.
    assert gradient_width_m(1e-3, 1e-9, 1.0) == pytest.approx(1e-3 + 2e-9, rel=1e-15)


def test_pair_design_object_matches_functions():
    gas = get_gas("He")
    pd = PairDesign(gas, 13.52)
    lam = mean_free_path_hard_sphere_m(293.15, 13.52, D_HE)
    expected = normal_force_N(
        1.0, gap_m=1e-3, mean_free_path_m=lam, perimeter_m=0.32, alpha=0.51, diameter_m=D_HE
    ) + shear_force_corrected_N(
        1.0,
        length_m=0.13,
        width_m=0.03,
        gap_m=1e-3,
        mean_free_path_m=lam,
        alpha=0.51,
        diameter_m=D_HE,
    )
    assert pd.force_per_K_N == pytest.approx(expected, rel=1e-14)
    assert pd.knudsen == pytest.approx(lam / 1e-3)
