"""The vane/TED thermal path against independent hand computations.

Every expected value here is computed in the test from the equations of docs/dynamics.md,
docs/allocation.md, the module docstrings (radopt.physics.gas_conduction, radopt.physics.ted,
radopt.dynamics.model, radopt.spacecraft.thermal) and ../shared/DESIGN.md, with the constants
written out. The library is only asked for the quantity under test; its parameter values
(vane size, gap, gas, TED) are read from problems/spacecraft/cubesat_3u.toml.
"""

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve

from radopt.dynamics.model import AttitudeModel
from radopt.mpc.inner_loop import InnerLoop
from radopt.physics.gas_conduction import gap_conductance_W_per_K
from radopt.physics.ted import ted_current_for_heat_A
from radopt.spacecraft.loader import load_spacecraft
from radopt.spacecraft.thermal import pair_thermal, power_coefficients_W_per_K2, steady_pair_power_W

SC_FILE = Path(__file__).resolve().parents[1] / "problems" / "spacecraft" / "cubesat_3u.toml"

# constants, written here (not imported from radopt)
K_B = 1.380649e-23  # J/K, exact (SI 2019)
N_A = 6.02214076e23  # 1/mol, exact
M_HE = 4.002602e-3 / N_A  # kg, helium atom = 6.6465e-27 kg
SIGMA = 5.670374419e-8  # W/(m^2 K^4)
GAMMA_HE = 5.0 / 3.0  # monatomic


@pytest.fixture(scope="module")
def sc():
    return load_spacecraft(SC_FILE)


@pytest.fixture(scope="module")
def raw():
    """The spacecraft file as plain TOML, for the numbers the hand computations use."""
    with open(SC_FILE, "rb") as fh:
        return tomllib.load(fh)


def hand_pair0(sc, raw):
    """Pair 0's numbers, from the TOML file (gas alpha/kappa and vane material from the objects)."""
    act = raw["actuators"][0]
    v, ted = act["vane"], act["ted"]
    pair = sc.pairs[0]
    assert act["gas"] == "He/paper" and pair.gas.symbol == "He"
    mat = pair.vane  # density and specific heat are defaults, not in the file
    return dict(
        A=v["length_m"] * v["width_m"],  # 0.13 * 0.03 = 3.9e-3 m^2
        d=v["gap_m"],  # 1 mm
        eps=v["emissivity"],  # 0.1
        C=v["length_m"]
        * v["width_m"]
        * v["thickness_m"]
        * mat.density_kg_per_m3
        * mat.specific_heat_J_per_kgK,  # 0.13*0.03*0.0005*2700*900 = 4.7385 J/K
        S=ted["seebeck_V_per_K"],
        R=ted["resistance_ohm"],
        K=ted["conductance_W_per_K"],
        p_fill=act["pressure_Pa"],  # 13.52 Pa at the fill (= nominal sink) temperature
        T_fill=raw["thermal"]["sink_temperature_K"],  # 293.15 K
        alpha=pair.gas.alpha,  # 0.51 (paper preset), an input
        kappa=pair.gas.thermal_conductivity_W_per_mK,  # 0.1513 W/(m K), an input
    )


# -- (a) gas conductance by hand --------------------------------------------------------------


def h_free_molecular(alpha, p, T):
    """Kennard: alpha/(2-alpha) (gamma+1)/(2(gamma-1)) p sqrt(k/(2 pi m T)), W/(m^2 K)."""
    energy = (GAMMA_HE + 1.0) / (2.0 * (GAMMA_HE - 1.0))  # (8/3)/(4/3) = 2 for a monatomic gas
    return alpha / (2.0 - alpha) * energy * p * math.sqrt(K_B / (2.0 * math.pi * M_HE * T))


def G_gas_hand(h, p, T):
    """Sherman: h = h_fm / (1 + h_fm/h_c), h_c = kappa/d; G = A h, W/K."""
    h_fm = h_free_molecular(h["alpha"], p, T)
    h_c = h["kappa"] / h["d"]
    return h["A"] * h_fm / (1.0 + h_fm / h_c)


def test_helium_mass_constant():
    assert M_HE == pytest.approx(6.6465e-27, rel=1e-4)


@pytest.mark.parametrize("T", [293.15, 250.0, 340.0])
def test_gas_conductance_free_molecular_limit(sc, raw, T):
    # p = 1e-8 Pa: h_fm ~ 0.73 W/(m^2 K Pa) * 1e-8 Pa = 7e-9 << h_c = 151.3 W/(m^2 K), so the
    # Sherman correction h_fm/h_c ~ 5e-11 is below the tolerance: G -> A h_fm exactly.
    h = hand_pair0(sc, raw)
    pair = sc.pairs[0]
    p = 1e-8
    # at 293.15 K: sqrt(k/(2 pi m T)) = sqrt(1.380649e-23/(2 pi 6.6465e-27 293.15)) = 1.0619;
    # alpha_eff = 0.51/1.49 = 0.34228; energy factor 2 -> h_fm/p = 0.7270 W/(m^2 K Pa)
    G_fm = (
        h["A"]
        * h["alpha"]
        / (2 - h["alpha"])
        * (GAMMA_HE + 1)
        / (2 * (GAMMA_HE - 1))
        * p
        * math.sqrt(K_B / (2 * math.pi * M_HE * T))
    )
    if T == 293.15:
        assert G_fm / (h["A"] * p) == pytest.approx(0.7270, rel=1e-3)
    G = gap_conductance_W_per_K(pair.gas, p, T, h["d"], h["A"])
    assert float(G) == pytest.approx(G_fm, rel=1e-9)


@pytest.mark.parametrize("T", [293.15, 340.0])
def test_gas_conductance_continuum_limit(sc, raw, T):
    # p = 1e13 Pa: h_fm ~ 7e12 >> h_c = kappa/d = 0.1513/0.001 = 151.3 W/(m^2 K);
    # G -> A kappa / d = 3.9e-3 * 151.3 = 0.59007 W/K, independent of p and T
    h = hand_pair0(sc, raw)
    G = gap_conductance_W_per_K(sc.pairs[0].gas, 1e13, T, h["d"], h["A"])
    assert h["A"] * h["kappa"] / h["d"] == pytest.approx(0.59007, rel=1e-4)
    assert float(G) == pytest.approx(h["A"] * h["kappa"] / h["d"], rel=1e-9)


@pytest.mark.parametrize("p", [0.5, 13.52, 100.0, 1000.0])
def test_gas_conductance_sherman_between(sc, raw, p):
    # at the fill pressure 13.52 Pa, 293.15 K: h_fm = 0.7270 * 13.52 = 9.829 W/(m^2 K),
    # h = 9.829 / (1 + 9.829/151.3) = 9.229 W/(m^2 K), G = 3.9e-3 * 9.229 = 0.03599 W/K
    # (docs/dynamics.md: 0.036 W/K); at 1000 Pa h_fm/h_c ~ 4.8, far from both limits
    h = hand_pair0(sc, raw)
    T = 293.15
    G = gap_conductance_W_per_K(sc.pairs[0].gas, p, T, h["d"], h["A"])
    assert float(G) == pytest.approx(G_gas_hand(h, p, T), rel=1e-9)
    if p == 13.52:
        assert float(G) == pytest.approx(0.03599, rel=1e-3)
    # the interpolation really matters here: neither limit alone is within 1e-3
    G_fm = h["A"] * h_free_molecular(h["alpha"], p, T)
    G_c = h["A"] * h["kappa"] / h["d"]
    assert abs(float(G) / G_fm - 1) > 1e-3 and abs(float(G) / G_c - 1) > 1e-3


def test_gas_conductance_alpha_override(sc, raw):
    # alpha passed explicitly replaces the gas's own (alpha_eff = 0.8/1.2 = 2/3)
    h = dict(hand_pair0(sc, raw), alpha=0.8)
    G = gap_conductance_W_per_K(sc.pairs[0].gas, 13.52, 300.0, h["d"], h["A"], alpha=0.8)
    assert float(G) == pytest.approx(G_gas_hand(h, 13.52, 300.0), rel=1e-9)


# -- (b) two-vane energy balance with radiation ------------------------------------------------


def vane_net_heat(h, I_v, I_w, T_v, T_w, T_s):
    """C dT_v/dt of vane v with partner w (docs/dynamics.md), W."""
    eps = h["eps"]
    eps_gap = 1.0 / (2.0 / eps - 1.0)  # two parallel grey plates: 1/(2/0.1 - 1) = 1/19
    T_gas = 0.5 * (T_v + T_w)
    p_gas = h["p_fill"] * T_gas / h["T_fill"]  # sealed chamber: fixed number density
    G = G_gas_hand(h, p_gas, T_gas)
    return (
        h["S"] * I_v * T_v
        + 0.5 * h["R"] * I_v**2
        - h["K"] * (T_v - T_s)
        - G * (T_v - T_w)
        - eps_gap * SIGMA * h["A"] * (T_v**4 - T_w**4)
        - eps * SIGMA * h["A"] * (T_v**4 - T_s**4)
    )


def solve_two_vanes(h, I_a, I_b, T_s):
    """Steady (T_a, T_b): fsolve, then Newton with a central-difference Jacobian to polish."""

    def r(T):
        return np.array(
            [
                vane_net_heat(h, I_a, I_b, T[0], T[1], T_s),
                vane_net_heat(h, I_b, I_a, T[1], T[0], T_s),
            ]
        )

    T = fsolve(r, [T_s + 1.0, T_s - 1.0], xtol=1e-12)
    for _ in range(5):
        Jm = np.empty((2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = 1e-4
            Jm[:, j] = (r(T + e) - r(T - e)) / 2e-4
        T = T - np.linalg.solve(Jm, r(T))
    assert np.max(np.abs(r(T))) < 1e-14
    return T


def thermal_slices(model):
    """(T_a slice, T_b slice) of the state, from the model's layout if it has one."""
    n = model.n_pairs
    lay = getattr(model, "layout", None)
    for a, b in (("T_a", "T_b"), ("T_a_K", "T_b_K")):
        if lay is not None and hasattr(lay, a) and hasattr(lay, b):
            sa, sb = getattr(lay, a), getattr(lay, b)
            if isinstance(sa, slice) and isinstance(sb, slice):
                return sa, sb
    # documented order: x = [q0..q3, w(3), T_a(n), T_b(n)]
    return slice(7, 7 + n), slice(7 + n, 7 + 2 * n)


def pair0_state(model, T_a, T_b):
    x = model.initial_state()
    sa, sb = thermal_slices(model)
    x[sa.start] = T_a
    x[sb.start] = T_b
    return x


def pair0_controls(model, I_a, I_b):
    n = model.n_pairs
    if model.controls == "pair":
        assert I_b == -I_a
        u = np.zeros(n)
        u[0] = I_a
    else:
        u = np.zeros(2 * n)
        u[0], u[n] = I_a, I_b
    return u


@pytest.mark.parametrize(
    "controls,I_a,I_b",
    [("pair", 0.057, -0.057), ("ted", 0.058, -0.055)],
)
def test_two_vane_steady_state_with_radiation(sc, raw, controls, I_a, I_b):
    # load to hold ~2 K: (G_gas + G_rad,gap) dT + (G_wall + K) dT/2
    # = (0.036 + 0.0012) 2 + (0.0022 + 0.027) 1 ~ 0.104 W; I ~ 0.104 / (S T) ~ 0.056 A
    h = hand_pair0(sc, raw)
    model = AttitudeModel(sc, actuator="thermal", controls=controls)
    p = model.nominal_params()
    T_s = p.sink_temperature_K
    assert T_s == h["T_fill"]
    Ta, Tb = solve_two_vanes(h, I_a, I_b, T_s)
    assert 1.9 < Ta - Tb < 2.1
    x = pair0_state(model, Ta, Tb)
    u = pair0_controls(model, I_a, I_b)
    pv = p.to_vector()
    xdot = np.asarray(model.f(x, u, pv)).ravel()
    sa, sb = thermal_slices(model)
    # every vane is in equilibrium: pair 0 by the hand solution, the others at T_s, no current
    assert np.max(np.abs(h["C"] * xdot[sa])) < 1e-9
    assert np.max(np.abs(h["C"] * xdot[sb])) < 1e-9
    y = model.evaluate_outputs(x, u, pv)
    n = model.n_pairs
    P_a = h["S"] * I_a * (Ta - T_s) + h["R"] * I_a**2  # TED power S I (T_v - T_s) + R I^2
    P_b = h["S"] * I_b * (Tb - T_s) + h["R"] * I_b**2
    ted = y["ted_power_W"]
    assert ted[0] == pytest.approx(P_a, rel=1e-12)
    assert ted[n] == pytest.approx(P_b, rel=1e-12)
    assert np.all(np.delete(ted, [0, n]) == 0.0)
    assert y["power_W"][0] == pytest.approx(P_a + P_b, rel=1e-12)
    # steady state: all electrical power leaves to the structure (nothing is stored)
    assert y["heat_to_sink_W"][0] == pytest.approx(y["power_W"][0], rel=1e-9, abs=1e-12)
    assert y["dT_K"][0] == pytest.approx(Ta - Tb, rel=1e-12)
    assert y["currents_A"][0] == I_a and y["currents_A"][n] == I_b


def test_vane_heat_balance_off_equilibrium(sc, raw):
    # an arbitrary state and currents (not a steady state): C dT/dt of both vanes of pair 0
    # equals the hand balance, and heat to sink = power - stored heat
    h = hand_pair0(sc, raw)
    model = AttitudeModel(sc, actuator="thermal", controls="ted")
    p = model.nominal_params()
    T_s = p.sink_temperature_K
    Ta, Tb, I_a, I_b = T_s + 3.1, T_s - 1.7, 0.07, -0.02
    x, u = pair0_state(model, Ta, Tb), pair0_controls(model, I_a, I_b)
    xdot = np.asarray(model.f(x, u, p.to_vector())).ravel()
    sa, sb = thermal_slices(model)
    qa = vane_net_heat(h, I_a, I_b, Ta, Tb, T_s)
    qb = vane_net_heat(h, I_b, I_a, Tb, Ta, T_s)
    assert abs(qa) > 0.01 and abs(qb) > 0.01
    assert h["C"] * xdot[sa.start] == pytest.approx(qa, abs=1e-12)
    assert h["C"] * xdot[sb.start] == pytest.approx(qb, abs=1e-12)
    y = model.evaluate_outputs(x, u, p.to_vector())
    assert y["heat_to_sink_W"][0] == pytest.approx(y["power_W"][0] - qa - qb, abs=1e-12)


# -- (c) steady-state power for the allocator, TED current root --------------------------------


def hand_steady_pair_power(h, dT, T_s):
    """TED power to hold T_s +- dT/2 (both vanes) in steady state, W.

    Each TED supplies its vane's net loss Q at those temperatures (docs/dynamics.md balance,
    TED conduction carried by the TED equation): gas conductance at T_gas = T_s and the fill
    pressure, radiation across the gap (eps_gap) and to the wall (eps) by the T^4 law.
    The current is the root of R/2 I^2 + S T_v I - (Q + K (T_v - T_s)) = 0 nearest zero,
    with the VANE temperature in the Peltier term.
    """
    S, R, K, A, eps = h["S"], h["R"], h["K"], h["A"], h["eps"]
    eps_gap = 1.0 / (2.0 / eps - 1.0)
    u = abs(dT)
    T_h, T_c = T_s + u / 2, T_s - u / 2
    T_gas = 0.5 * (T_h + T_c)  # = T_s, so p = p_fill
    G_gas = G_gas_hand(h, h["p_fill"] * T_gas / h["T_fill"], T_gas)
    gap = G_gas * u + eps_gap * SIGMA * A * (T_h**4 - T_c**4)  # hot -> cold
    Q_h = gap + eps * SIGMA * A * (T_h**4 - T_s**4)  # hot vane: loses to partner and wall
    Q_c = -gap + eps * SIGMA * A * (T_c**4 - T_s**4)  # cold vane: gains from partner and wall
    P = 0.0
    for Q, T_v in ((Q_h, T_h), (Q_c, T_c)):
        b, c = S * T_v, Q + K * (T_v - T_s)
        I = (-b + math.sqrt(b * b + 2 * R * c)) / R  # root of R/2 I^2 + b I - c nearest zero
        assert abs(S * I * T_v + R * I * I / 2 - K * (T_v - T_s) - Q) < 1e-14
        P += S * I * (T_v - T_s) + R * I * I
    return P


@pytest.mark.parametrize("dT", [0.5, 2.0, -2.0])
def test_steady_pair_power_by_hand(sc, raw, dT):
    # dT = 2 K: net loss ~ 0.0766 W per vane (+ K dT/2 = 0.027 W through the TED itself),
    # P ~ 4.0e-3 W for the pair
    h = hand_pair0(sc, raw)
    T_s = sc.sink_temperature_K
    P = float(steady_pair_power_W(pair_thermal(sc.pairs[0], T_s), dT, T_s))
    assert P == pytest.approx(hand_steady_pair_power(h, dT, T_s), rel=1e-9)


def test_power_coefficient_bounds_hand_power(sc, raw):
    # the allocator's c_0 dT^2 never underestimates the (documented) steady power on |dT| <= 2 K
    h = hand_pair0(sc, raw)
    T_s = sc.sink_temperature_K
    c0 = power_coefficients_W_per_K2(sc)[0]
    dTs = np.linspace(0.01, sc.limits.dT_max_K, 60)
    ratio = [hand_steady_pair_power(h, d, T_s) / d**2 for d in dTs]
    assert c0 >= max(ratio) and c0 == pytest.approx(max(ratio), rel=1e-4)


@pytest.mark.parametrize("Q", [0.05, -0.05, 0.2, 0.0])
def test_ted_current_root_uses_vane_temperature(sc, Q):
    # vane 20 K above the sink: with the sink temperature in the Peltier term the residual
    # would be S I (T_v - T_s) = 6.3e-3 * I * 20 ~ 0.13 I W, far above 1e-12 W
    ted = sc.pairs[0].ted
    S, R, K = 6.3e-3, 0.52, 0.027  # cubesat_3u.toml
    assert (ted.seebeck_V_per_K, ted.resistance_ohm, ted.conductance_W_per_K) == (S, R, K)
    T_s = 293.15
    T_v = T_s + 20.0
    I = float(ted_current_for_heat_A(ted, Q, T_v, T_s))
    assert abs(S * I * T_v + R * I**2 / 2 - K * (T_v - T_s) - Q) < 1e-12
    # and it is the root nearest zero (the other root is below -2 S T_v / R ~ -7.6 A)
    assert abs(I) < 1.0


# -- (d) inner-loop power guard ----------------------------------------------------------------


def true_pair_power(S, R, i, Ta, Tb, T_s):
    """sum over pairs of S i (Ta - Ts) + R i^2 + S (-i) (Tb - Ts) + R i^2, W."""
    return float(np.sum(S * i * (Ta - T_s) + R * i**2 + S * (-i) * (Tb - T_s) + R * i**2))


@pytest.mark.parametrize("mixed", [False, True])
def test_inner_loop_power_guard_reaches_the_limit(sc, mixed):
    n = sc.n_pairs
    T_s = sc.sink_temperature_K
    S, R = 6.3e-3, 0.52  # every pair's TED in cubesat_3u.toml
    P_max = sc.limits.power_max_W  # 0.05 W
    assert P_max == 0.05
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) if mixed else np.ones(n)
    Ta, Tb = T_s + sign * 1.0, T_s - sign * 1.0  # measured vanes at +-1 K
    dT_meas = Ta - Tb
    dT_cmd = 5.0 * sign  # far beyond what 0.05 W can hold on 24 pairs
    # unguarded (P_max out of reach): the currents saturate near 0.2 A, power ~ 24 * 0.044 W
    big = dataclasses.replace(sc, limits=dataclasses.replace(sc.limits, power_max_W=100.0))
    # the measured +-2 K is the dT limit itself: the dT guard (tested in
    # test_failure_paths_two.py) is set out of the way to see the power guard alone
    i_free = InnerLoop(big, 1.0, dT_max_K=50.0).command(dT_cmd, dT_meas, Ta, Tb)
    assert true_pair_power(S, R, i_free, Ta, Tb, T_s) > 5 * P_max
    i = InnerLoop(sc, 1.0, dT_max_K=50.0).command(dT_cmd, dT_meas, Ta, Tb)
    P = true_pair_power(S, R, i, Ta, Tb, T_s)
    assert P <= P_max
    # scaled down to the limit, not to zero: within 1 % at the sample (the guard keeps room
    # for the rise of dT the held current brings over the interval, see InnerLoop)
    assert P >= P_max * (1 - 1e-2)
    # a common scale: the direction of the command is kept
    k = i / i_free
    assert np.all(k > 0) and np.ptp(k) < 1e-12
