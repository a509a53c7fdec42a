"""Attitude, thermal and disturbance models against closed forms and conservation laws."""

import copy
import tomllib

import casadi as ca
import numpy as np
import pytest

from radopt.dynamics.disturbances import (
    gravity_gradient_torque_body,
    peak_srp_torque_Nm,
    srp_force_torque_body,
)
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.plant import Plant
from radopt.dynamics.quaternion import (
    attitude_error_small_rad,
    quat_derivative,
    quat_from_axis_angle,
    quat_multiply,
    rotation_matrix_body_to_inertial,
)
from radopt.dynamics.rigid_body import propagate_attitude
from radopt.errors import InputError
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.physics.gas_conduction import gap_conductance_W_per_K
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K
from radopt.spacecraft.loader import DEFAULT_SPACECRAFT, load_spacecraft, spacecraft_from_dict

SC = load_spacecraft()
ARCSEC = np.pi / 180 / 3600
J_FULL = np.array([[0.042, 0.0012, -0.0008], [0.0012, 0.040, 0.0005], [-0.0008, 0.0005, 0.0067]])


def momentum_energy(J, q, w):
    R = rotation_matrix_body_to_inertial(q)
    return R @ (J @ w), 0.5 * w @ J @ w


def test_hamilton_product_and_rotation():
    # i (x) j = k
    np.testing.assert_allclose(quat_multiply([0, 1, 0, 0], [0, 0, 1, 0]), [0, 0, 0, 1])
    # 90 deg about z maps body x to inertial y
    q = quat_from_axis_angle([0, 0, 1], np.pi / 2)
    np.testing.assert_allclose(
        rotation_matrix_body_to_inertial(q) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    # v_I = q (x) (0, v) (x) q* agrees with R(q) v
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    v = rng.normal(size=3)
    qc = q * np.array([1, -1, -1, -1])
    vq = quat_multiply(quat_multiply(q, np.concatenate([[0], v])), qc)
    np.testing.assert_allclose(vq[1:], rotation_matrix_body_to_inertial(q) @ v, atol=1e-14)


def test_quaternion_norm_is_invariant_of_kinematics():
    # d|q|^2/dt = 2 q . q_dot = 0 for any q, w (symbolically, CasADi)
    q, w = ca.SX.sym("q", 4), ca.SX.sym("w", 3)
    f = ca.Function("f", [q, w], [ca.dot(q, quat_derivative(q, w))])
    rng = np.random.default_rng(1)
    for _ in range(10):
        assert abs(float(f(rng.normal(size=4), rng.normal(size=3)))) < 1e-15


def test_torque_free_conserves_momentum_and_energy_numpy_route():
    q0 = quat_from_axis_angle([1, 2, 3], 0.7)
    w0 = np.array([0.05, -0.03, 0.2])
    t = np.linspace(0, 1000, 11)
    q, w = propagate_attitude(J_FULL, q0, w0, t, np.zeros((10, 3)))
    H0, E0 = momentum_energy(J_FULL, q[0], w[0])
    for k in range(len(t)):
        assert np.allclose(np.linalg.norm(q[k]), 1.0, atol=1e-14)
        H, E = momentum_energy(J_FULL, q[k], w[k])
        assert np.linalg.norm(H - H0) / np.linalg.norm(H0) < 1e-9
        assert abs(E - E0) / E0 < 1e-9


def test_torque_free_conserves_momentum_and_energy_casadi_plant():
    # the same physics through the CasADi model and CVODES (ideal actuator, zero torque)
    data = tomllib.loads(DEFAULT_SPACECRAFT.read_text())
    data["spacecraft"]["inertia_kgm2"] = J_FULL.tolist()
    sc = spacecraft_from_dict(data)
    m = AttitudeModel(sc, actuator="ideal", srp=False)
    plant = Plant(
        m,
        dt_s=100.0,
        tolerances={"abstol": 1e-14, "reltol": 1e-13, "linear_multistep_method": "adams"},
    )
    q0 = quat_from_axis_angle([1, 2, 3], 0.7)
    w0 = np.array([0.05, -0.03, 0.2])
    traj = plant.simulate(m.initial_state(q0, w0), np.zeros((10, 3)))
    H0, E0 = momentum_energy(J_FULL, q0, w0)
    H, E = momentum_energy(J_FULL, traj.x[-1, :4], traj.x[-1, 4:7])
    assert np.linalg.norm(H - H0) / np.linalg.norm(H0) < 1e-9
    assert abs(E - E0) / E0 < 1e-9
    # ... and agrees with the NumPy route to 0.01 arcsec after 1000 s of tumbling
    q_np, _ = propagate_attitude(J_FULL, q0, w0, traj.t_s, np.zeros((10, 3)))
    err = attitude_error_small_rad(traj.x[:, :4], q_np[-1])[-1]
    assert err < 0.01 * ARCSEC


def test_single_axis_constant_torque_closed_form():
    # from rest about z: w = tau t / J, theta = tau t^2 / (2 J); q = [cos th/2, 0, 0, sin th/2]
    J = np.diag([0.042, 0.042, 0.0067])
    tau = 1e-6
    t = np.linspace(0, 600, 7)
    q, w = propagate_attitude(J, [1, 0, 0, 0], [0, 0, 0], t, np.tile([0, 0, tau], (6, 1)))
    th = tau * t**2 / (2 * 0.0067)
    q_ref = np.column_stack([np.cos(th / 2), 0 * t, 0 * t, np.sin(th / 2)])
    np.testing.assert_allclose(w[:, 2], tau * t / 0.0067, rtol=1e-10)
    assert attitude_error_small_rad(q, q_ref).max() < 0.01 * ARCSEC


def test_tumbling_600s_accuracy_against_closed_form_spin():
    # a callable torque of zero, 600 s spin at 1 rad/s about the major axis: q = exp(w t / 2)
    J = np.diag([0.042, 0.040, 0.0067])
    t = np.linspace(0, 600, 13)
    q, _ = propagate_attitude(J, [1, 0, 0, 0], [1.0, 0, 0], t, lambda tt: np.zeros(3))
    q_ref = np.column_stack([np.cos(t / 2), np.sin(t / 2), 0 * t, 0 * t])
    assert attitude_error_small_rad(q, q_ref).max() < 0.01 * ARCSEC


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(q0=[1, 0.1, 0, 0]), "q0 is not a unit quaternion"),
        (dict(q0=[np.nan, 0, 0, 1]), "q0 must be finite"),
        (dict(inertia_kgm2=[[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]), "inertia_kgm2 is not symmetric"),
        (dict(inertia_kgm2=np.diag([1.0, -1.0, 1.0])), "not positive definite"),
        (dict(torque_Nm=np.zeros((3, 3))), r"torque_Nm must have shape \(4, 3\)"),
    ],
)
def test_propagate_bad_input(kwargs, pattern):
    args = dict(
        inertia_kgm2=np.eye(3),
        q0=[1, 0, 0, 0],
        w0_radps=[0, 0, 0],
        times_s=np.arange(5.0),
        torque_Nm=np.zeros((4, 3)),
    )
    args.update(kwargs)
    with pytest.raises(InputError, match=pattern):
        propagate_attitude(**args)


def test_srp_hand_computed_facet():
    # sun along +x body: only the +x face (A = 0.1 x 0.3405 m) is lit, cos = 1:
    # P = 1367 / 299792458 = 4.559822e-6 N/m^2
    # F = -P A (1 - rho_s + 2 rho_s + 2 rho_d / 3) x = -4.559822e-6 * 0.03405 * 1.3 x
    #   = -2.018433e-7 N x; offset delta = (0, 0.01, 0): tau = (0.05, 0.01, 0) x F
    #   = (0, 0, -0.01 Fx) = (0, 0, 2.018433e-9) N m
    F, T = srp_force_torque_body(
        np.array([1.0, 0, 0]), np.array([0.1, 0.1, 0.3405]), 0.1, 0.3, np.array([0.0, 0.01, 0.0])
    )
    P = SOLAR_PRESSURE_1AU_N_PER_M2
    assert P == pytest.approx(4.559822e-6, rel=1e-6)
    np.testing.assert_allclose(F, [-P * 0.03405 * 1.3, 0, 0], rtol=1e-12)
    np.testing.assert_allclose(T, [0, 0, 0.01 * P * 0.03405 * 1.3], rtol=1e-12, atol=1e-24)


def test_default_srp_peak_near_paper_value():
    peak = peak_srp_torque_Nm(
        SC.dimensions_m, SC.surface.specular, SC.surface.diffuse, SC.surface.cp_offset_m, 3000
    )
    assert 1.9e-9 < peak < 2.3e-9  # paper: maximum 2.1e-9 N m


def test_gravity_gradient_hand():
    # J = diag(a, b, c), o = (1, 0, 1)/sqrt(2): o x J o = (o_y o_z (c - b), o_z o_x (a - c),
    # o_x o_y (b - a)) = (0, (a - c)/2, 0)
    J = np.diag([0.042, 0.040, 0.0067])
    o = np.array([1, 0, 1]) / np.sqrt(2)
    np.testing.assert_allclose(
        gravity_gradient_torque_body(J, o, 2.0), [0, 2.0 * (0.042 - 0.0067) / 2, 0], atol=1e-18
    )


def test_force_torque_and_kn_consistent_with_physics():
    m = AttitudeModel(SC, srp=False)
    Ts = SC.sink_temperature_K
    dT = np.linspace(-1.0, 1.0, 24)
    x = m.initial_state()
    x[7:31] = Ts + dT / 2
    x[31:55] = Ts - dT / 2
    y = m.evaluate_outputs(x, np.zeros(24), m.nominal_params().to_vector())
    for i in (0, 5, 20):
        pd = SC.pairs[i].design(Ts)
        assert y["force_N"][i] == pytest.approx(pd.force_N(dT[i]), rel=1e-10)
        assert y["knudsen"][i] == pytest.approx(pd.knudsen, rel=1e-12)
    # body torque = B dT with the allocator's effectiveness matrix
    np.testing.assert_allclose(
        y["torque_Nm"], effectiveness_matrix_Nm_per_K(SC) @ dT, rtol=1e-10, atol=1e-17
    )


def test_plant_parameters_differ_when_told():
    m = AttitudeModel(SC, srp=False)
    x = m.initial_state()
    x[7] += 0.5
    x[31] -= 0.5
    nominal = m.nominal_params()
    y0 = m.evaluate_outputs(x, np.zeros(24), nominal.to_vector())
    y1 = m.evaluate_outputs(x, np.zeros(24), nominal.with_(force_gain=1.1).to_vector())
    np.testing.assert_allclose(y1["torque_Nm"], 1.1 * y0["torque_Nm"], rtol=1e-12)
    f0 = np.asarray(m.f(x, np.zeros(24), nominal.to_vector())).ravel()
    J2 = nominal.inertia_kgm2 * np.array([[1.05, 1, 1], [1, 1, 1], [1, 1, 1]])
    f1 = np.asarray(m.f(x, np.zeros(24), nominal.with_(inertia_kgm2=J2).to_vector())).ravel()
    assert f1[4] == pytest.approx(f0[4] / 1.05, rel=1e-12)  # w_x dot, diagonal J


def _no_radiation_spacecraft():
    data = tomllib.loads(DEFAULT_SPACECRAFT.read_text())
    data = copy.deepcopy(data)
    for act in data["actuators"]:
        act["vane"]["emissivity"] = 0.0
    return spacecraft_from_dict(data)


def test_thermal_steady_state_against_linear_network():
    sc = _no_radiation_spacecraft()
    m = AttitudeModel(sc, srp=False, controls="ted")
    plant = Plant(m, dt_s=500.0)
    I = np.zeros(48)
    I[0], I[24] = 0.03, -0.02  # pair 0: vane a heated, vane b cooled
    traj = plant.simulate(m.initial_state(), np.tile(I, (8, 1)))  # 4000 s >> C/(G+K) ~ 80 s
    Ta, Tb = traj.x[-1, 7], traj.x[-1, 31]
    pair, Ts = sc.pairs[0], sc.sink_temperature_K
    S, R, K = pair.ted.seebeck_V_per_K, pair.ted.resistance_ohm, pair.ted.conductance_W_per_K
    Tg = 0.5 * (Ta + Tb)
    G = gap_conductance_W_per_K(
        pair.gas, pair.pressure_Pa * Tg / Ts, Tg, pair.vane.gap_m, pair.vane.area_m2
    )
    # 0 = S Ia Ta + R Ia^2/2 - K (Ta - Ts) - G (Ta - Tb);  same for b with the sign of G flipped
    Ia, Ib = 0.03, -0.02
    M = np.array([[S * Ia - K - G, G], [G, S * Ib - K - G]])
    rhs = -np.array([0.5 * R * Ia**2 + K * Ts, 0.5 * R * Ib**2 + K * Ts])
    Ta_ref, Tb_ref = np.linalg.solve(M, rhs)
    assert Ta == pytest.approx(Ta_ref, abs=1e-7)
    assert Tb == pytest.approx(Tb_ref, abs=1e-7)
    # untouched pairs stay at the sink temperature
    assert np.allclose(traj.x[-1, 8:31], Ts, atol=1e-9)


def test_energy_bookkeeping():
    # electrical energy in = heat rejected to the structure + heat stored in the vanes
    m = AttitudeModel(SC, srp=False, controls="ted")
    plant = Plant(m, dt_s=10.0, quadratures=True)
    rng = np.random.default_rng(3)
    U = rng.uniform(-0.05, 0.05, size=(30, 48))
    traj = plant.simulate(m.initial_state(), U)
    C = np.array([p.vane.heat_capacity_J_per_K for p in SC.pairs])
    stored = np.sum(C * (traj.x[-1, 7:31] - traj.x[0, 7:31])) + np.sum(
        C * (traj.x[-1, 31:55] - traj.x[0, 31:55])
    )
    e_in, e_sink = traj.energy_in_J[-1], traj.energy_to_sink_J[-1]
    assert e_in > 0
    assert e_in == pytest.approx(e_sink + stored, rel=1e-7)


def test_schedule_with_wrong_channels_is_an_error():
    m = AttitudeModel(SC)
    plant = Plant(m, dt_s=1.0)
    with pytest.raises(InputError, match="schedule has 3 channels, the model takes 24"):
        plant.simulate(m.initial_state(), np.zeros((5, 3)))
    with pytest.raises(InputError, match="x0 has 7 entries, the model has 55 states"):
        plant.simulate(np.zeros(7), np.zeros((5, 24)))
