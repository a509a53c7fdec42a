"""Tests that catch faults which once passed the whole suite (expected values by hand).

Each test names the fault it is there for. The expected side never calls the library's
physics: gravity gradient, rigid-body rates, TED power and torque-free motion are computed here.
"""

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.open_loop import load_open_loop, run_open_loop
from radopt.mpc.base import Reference, StepStatus
from radopt.mpc.nmpc import FullNMPC, NmpcSettings
from radopt.mpc.observer import ResidualTorqueObserver
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario
from radopt.mpc.torque_level import PDController
from radopt.spacecraft.loader import load_spacecraft

ROOT = Path(__file__).resolve().parents[1]
SC_FILE = ROOT / "problems" / "spacecraft" / "cubesat_3u.toml"
HOLD = ROOT / "problems" / "hold_srp.toml"

MU = 3.986004418e14  # m^3/s^2, Earth (WGS-84 / EGM96)
R_E = 6_378_137.0  # m, equatorial radius

with open(SC_FILE, "rb") as _fh:
    _RAW = tomllib.load(_fh)
J_NOM = np.array(_RAW["spacecraft"]["inertia_kgm2"])  # diag(0.04198, 0.04198, 0.006667)


def rot_y(theta):
    """Rotation matrix body -> inertial for a rotation by theta about y."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def q_about_y(theta):
    """Hamilton quaternion (scalar first) of the same rotation."""
    return [math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0]


THETA = math.radians(30.0)
ALT = 400e3


def gg_torque_hand(J, theta=THETA, alt=ALT):
    """3 mu/r^3 o x (J o), o = nadir in body axes; orbit phase 0: nadir_I = -x at t = 0.

    Rotation about y by theta: o_B = R^T (-1, 0, 0) = -(cos, 0, sin); for a diagonal J this is
    (0, gain sin cos (Jxx - Jzz), 0); at 400 km gain = 3 * 3.986e14 / 6778137^3 = 3.840e-6 1/s^2
    and tau_y = 3.840e-6 * 0.4330 * (0.04198 - 0.006667) = 5.87e-8 N m.
    """
    gain = 3.0 * MU / (R_E + alt) ** 3
    o = rot_y(theta).T @ np.array([-1.0, 0.0, 0.0])
    return gain * np.cross(o, J @ o)


SCENARIO = """
[problem]
name = "fault_probe"
spacecraft = "{sc}"
dt_s = 1.0
duration_s = {dur}
[initial]
q = {q}
w_radps = [0.0, 0.0, 0.0]
[[phases]]
t_s = 0.0
type = "hold"
[disturbances]
srp = false
gravity_gradient = {gg}
altitude_m = {alt}
torque_const_Nm = {tc}
{extra}
"""


def write_scenario(tmp_path, *, gg=True, tc=(0.0, 0.0, 0.0), dur=2.0, extra=""):
    f = tmp_path / "probe.toml"
    f.write_text(
        SCENARIO.format(
            sc=SC_FILE.as_posix(),
            dur=dur,
            q=list(q_about_y(THETA)),
            gg="true" if gg else "false",
            alt=ALT,
            tc=[float(v) for v in tc],
            extra=extra,
        )
    )
    return f


def load_truth(path, **kw):
    """The scenario with the controller fed the true state (no estimator in the loop)."""
    try:
        return load_scenario(path, estimator="truth", **kw)
    except TypeError:  # a version without estimators: the truth is all there is
        return load_scenario(path, **kw)


def first_step_rate_hand(J, tau, dt=1.0):
    # from rest, constant torque for dt: w = J^-1 tau dt (gyroscopic term ~ |w|^2 J, ~1e-12 of it)
    return np.linalg.solve(J, tau) * dt


# -- fault 5: gravity gradient never applied ---------------------------------------------------


def test_gravity_gradient_acts_in_closed_loop_plant(tmp_path):
    tau = gg_torque_hand(J_NOM)
    assert abs(tau[1]) > 5e-8 and tau[0] == 0 and tau[2] == 0
    sc = load_truth(write_scenario(tmp_path, gg=True))
    # what the plant is given at t = 0: the model's reported disturbance torque
    p = sc.disturbances.params_at(sc.plant_params, 0.0)
    y = sc.model.evaluate_outputs(sc.x0, np.zeros(sc.model.nu), p.to_vector())
    np.testing.assert_allclose(y["disturbance_torque_Nm"], tau, rtol=1e-9, atol=1e-20)
    # and what the controller does with it: the model knows the gravity gradient, so the PD
    # at zero error (SRP off) commands its opposite, -tau (the plant's response to the torque
    # alone: test_gravity_gradient_acts_open_loop)
    from radopt.mpc.runner import make_controller

    pd = make_controller(sc, "pd")
    cmd = pd.step(sc.x0, 0.0, sc.reference_at(0.0)).info["torque_cmd_Nm"]
    np.testing.assert_allclose(cmd, -tau, rtol=1e-9, atol=1e-20)
    run = run_closed_loop(sc, "pd", progress=False)
    assert np.max(np.abs(run.u[0])) > 0  # it acts from the first step


def test_gravity_gradient_off_means_no_torque(tmp_path):
    sc = load_truth(write_scenario(tmp_path, gg=False))
    p = sc.disturbances.params_at(sc.plant_params, 0.0)
    y = sc.model.evaluate_outputs(sc.x0, np.zeros(sc.model.nu), p.to_vector())
    assert np.all(y["disturbance_torque_Nm"] == 0.0)


OPEN_LOOP = """
[problem]
name = "gg_open_loop"
spacecraft = "{sc}"
actuator = "thermal"
controls = "pair"
duration_s = 2.0
dt_s = 1.0
[initial]
q = {q}
w_radps = [0.0, 0.0, 0.0]
[disturbances]
srp = false
gravity_gradient = true
altitude_m = {alt}
{extra}
"""


def gg_open_loop(tmp_path):
    f = tmp_path / "ol.toml"
    f.write_text(
        OPEN_LOOP.format(sc=SC_FILE.as_posix(), q=list(q_about_y(THETA)), alt=ALT, extra="")
    )
    prob = load_open_loop(f)
    return prob, run_open_loop(prob)[1]


def test_gravity_gradient_acts_open_loop(tmp_path):
    # zero commands from rest, vanes at the sink: the first-step rate is the gravity gradient's
    prob, traj = gg_open_loop(tmp_path)
    tau = gg_torque_hand(J_NOM)
    w1 = prob.model.layout.rate_radps(traj.x[1])
    np.testing.assert_allclose(w1, first_step_rate_hand(J_NOM, tau), rtol=1e-5, atol=1e-14)


def test_open_loop_reported_disturbance_is_what_the_plant_felt(tmp_path):
    # was a strict xfail: Plant.sample_outputs ignored params_at (issue #9, defect 1; fixed)
    _, traj = gg_open_loop(tmp_path)
    np.testing.assert_allclose(
        traj.outputs["disturbance_torque_Nm"][0], gg_torque_hand(J_NOM), rtol=1e-9, atol=1e-20
    )


# -- fault 6: [mismatch] inertia scale ignored -------------------------------------------------


def test_hold_srp_inertia_mismatch_reaches_the_plant():
    # hold_srp.toml: inertia_scale = [1.05, 0.95, 1.05] on the principal values
    with open(HOLD, "rb") as fh:
        scale = np.array(tomllib.load(fh)["mismatch"]["inertia_scale"])
    np.testing.assert_array_equal(scale, [1.05, 0.95, 1.05])
    sc = load_scenario(HOLD, duration_s=2.0)
    np.testing.assert_allclose(sc.plant_params.inertia_kgm2, np.diag(scale) @ J_NOM, rtol=1e-12)
    # the controller keeps the nominal model
    np.testing.assert_allclose(sc.controller_params.inertia_kgm2, J_NOM, rtol=1e-12)
    np.testing.assert_allclose(sc.model.nominal_params().inertia_kgm2, J_NOM, rtol=1e-12)


def test_inertia_mismatch_changes_the_plant_response(tmp_path):
    # a known constant torque from rest: the first-step rate follows the PLANT inertia
    scale = np.array([1.3, 0.8, 1.2])
    tc = np.array([2e-7, -1e-7, 5e-8])
    extra = "[mismatch]\ninertia_scale = [1.3, 0.8, 1.2]\n"
    sc = load_truth(write_scenario(tmp_path, gg=False, tc=tc, extra=extra))
    J_plant = np.diag(scale) @ J_NOM
    run = run_closed_loop(sc, "pd", progress=False)
    assert np.max(np.abs(run.u[0])) < 1e-15
    w1 = sc.model.layout.rate_radps(run.x[1])
    np.testing.assert_allclose(w1, first_step_rate_hand(J_plant, tc), rtol=1e-5)
    # the nominal inertia would give a rate off by the scale (20-30 %)
    assert np.all(np.abs(w1 / first_step_rate_hand(J_NOM, tc) - 1) > 0.1)


def test_open_loop_inertia_mismatch(tmp_path):
    f = tmp_path / "ol.toml"
    extra = "torque_const_Nm = [2e-7, -1e-7, 5e-8]\n[mismatch]\ninertia_scale = [1.3, 0.8, 1.2]\n"
    f.write_text(
        OPEN_LOOP.format(sc=SC_FILE.as_posix(), q=[1.0, 0.0, 0.0, 0.0], alt=ALT, extra=extra)
    )
    f.write_text(f.read_text().replace("gravity_gradient = true", "gravity_gradient = false"))
    prob = load_open_loop(f)
    J_plant = np.diag([1.3, 0.8, 1.2]) @ J_NOM
    np.testing.assert_allclose(prob.plant_params.inertia_kgm2, J_plant, rtol=1e-12)
    _, traj = run_open_loop(prob)
    w1 = prob.model.layout.rate_radps(traj.x[1])
    np.testing.assert_allclose(w1, first_step_rate_hand(J_plant, [2e-7, -1e-7, 5e-8]), rtol=1e-5)


# -- fault 8: NMPC power guard disabled --------------------------------------------------------


def test_nmpc_power_guard_limits_the_applied_command():
    sc = load_spacecraft(SC_FILE)
    model = AttitudeModel(sc, actuator="thermal", controls="pair")
    params = model.nominal_params()
    # the limits of cubesat_3u.toml and of the scenarios' [limits] (current 0.2 A)
    s = NmpcSettings(dT_max_K=2.0, power_max_W=0.05, current_max_A=0.2)
    ctrl = FullNMPC(model, params, s, mode="rti", control_dt_s=1.0)
    # The per-pair current box (equal power share) alone keeps the QP within P_max; widen it to
    # the raw current limit so the single RTI step (power linearised about the zero plan, where
    # its gradient is ~0) overshoots the power, as the guard is there for.
    ctrl._vmax = np.full(model.nu, s.current_max_A * (1 - s.margin) / s.current_scale_A)
    T_s = params.sink_temperature_K
    n = model.n_pairs
    sign = np.where(np.arange(n) % 3 == 0, -1.0, 1.0)
    Ta, Tb = T_s + 1.0 * sign, T_s - 1.0 * sign  # measured vanes at +-1 K
    x = model.layout.pack([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], Ta, Tb)
    q_ref = np.array([math.cos(0.01), *(math.sin(0.01) * np.array([1.0, 1.0, 1.0]) / math.sqrt(3))])
    res = ctrl.step(x, 0.0, Reference(q_ref, np.zeros(3), True))
    assert res.status is StepStatus.OK
    i = np.asarray(res.command)
    S, R = 6.3e-3, 0.52  # cubesat_3u.toml, every pair

    def true_power(i):
        # sum over pairs of S i (Ta - Ts) + R i^2 + S (-i) (Tb - Ts) + R i^2
        return float(np.sum(S * i * (Ta - T_s) + R * i**2 + S * (-i) * (Tb - T_s) + R * i**2))

    P_max = 0.05  # W, cubesat_3u.toml [limits]
    assert sc.limits.power_max_W == P_max
    assert true_power(i) <= P_max
    # the guard really acted: the QP's own step was above the limit, and it scaled to the
    # limit (with the controller's margin), not to zero
    scale = res.info["power_guard_scale"]
    assert scale < 0.5
    assert true_power(i / scale) > 2 * P_max
    assert true_power(i) == pytest.approx(P_max * (1 - s.margin), rel=1e-9)
    # the stored plan is the one applied
    np.testing.assert_allclose(res.plan[0], i, rtol=0, atol=0)


# -- fault 9: measurement delay ignored --------------------------------------------------------


@pytest.mark.parametrize("delay", [0, 3])
def test_controller_sees_the_delayed_measurement(monkeypatch, delay):
    sc = load_truth(HOLD, duration_s=8.0)
    x0 = sc.x0.copy()
    x0[:4] = [math.cos(5e-5), math.sin(5e-5), 0.0, 0.0]  # 20 arcsec about x
    sc = dataclasses.replace(sc, x0=x0, delay_steps=delay)
    seen = []
    orig = PDController.step

    def spy(self, x_meas, t_s, ref):
        seen.append((t_s, np.array(x_meas, dtype=float)))
        return orig(self, x_meas, t_s, ref)

    monkeypatch.setattr(PDController, "step", spy)
    run = run_closed_loop(sc, "pd", progress=False)
    assert len(seen) >= 8
    for t, xm in seen:
        k = int(round(t / sc.dt_s))
        np.testing.assert_array_equal(xm, run.x[max(0, k - delay)])
    if delay:
        # the delay matters: the true state has moved on
        assert not np.array_equal(run.x[5], run.x[5 - delay])
        # the first delay+1 commands are computed from x0
        assert all(np.array_equal(xm, x0) for t, xm in seen if t < (delay + 0.5) * sc.dt_s)


# -- fault 10: the observer's gyroscopic term -------------------------------------------------

J_TUMBLE = np.array([[0.050, 0.004, -0.002], [0.004, 0.040, 0.003], [-0.002, 0.003, 0.010]])


def euler_rates(J, w0, tau, times):
    """Independent integration of J w' = tau - w x J w (solve_ivp, DOP853, rtol 1e-12)."""
    Jinv = np.linalg.inv(J)
    sol = solve_ivp(
        lambda t, w: Jinv @ (tau - np.cross(w, J @ w)),
        (times[0], times[-1]),
        w0,
        method="DOP853",
        t_eval=times,
        rtol=1e-12,
        atol=1e-15,
    )
    assert sol.success
    return sol.y.T


def run_observer(J, W, tau_model, dt):
    obs = ResidualTorqueObserver(J, dt, beta=0.05)
    est = []
    for w in W:
        est.append(np.array(obs.update(w, tau_model), dtype=float))
    return np.array(est)


def test_observer_sees_no_torque_in_torque_free_tumbling():
    # |w| ~ 0.027 rad/s about a non-principal axis: gyroscopic torque |w x J w| ~ 1e-5 N m;
    # the one-step difference errs by ~dt/2 |d/dt (w x J w)| ~ 0.05 * 3e-7 = 1.5e-8 N m
    dt = 0.1
    t = np.arange(0, 60.0 + dt / 2, dt)
    W = euler_rates(J_TUMBLE, np.array([0.01, -0.015, 0.02]), np.zeros(3), t)
    gyro = np.array([np.linalg.norm(np.cross(w, J_TUMBLE @ w)) for w in W])
    assert gyro.min() > 1e-6
    est = run_observer(J_TUMBLE, W, np.zeros(3), dt)
    late = est[len(t) // 2 :]
    assert np.max(np.linalg.norm(late, axis=1)) < 0.01 * gyro.min()


def test_observer_estimates_a_constant_torque_while_tumbling():
    # the observer's low-pass is ~20 s whatever the interval (gain 0.05 per second): after
    # 100 s the error is below e^-5 of the torque
    dt = 0.1
    t = np.arange(0, 200.0 + dt / 2, dt)
    tau_c = np.array([3e-6, -2e-6, 1e-6])
    tau_known = np.array([1e-6, 1e-6, -2e-6])  # the part the model knows about
    W = euler_rates(J_TUMBLE, np.array([0.01, -0.015, 0.02]), tau_c + tau_known, t)
    est = run_observer(J_TUMBLE, W, tau_known, dt)
    late = est[len(t) // 2 :]
    err = np.max(np.linalg.norm(late - tau_c, axis=1))
    assert err < 0.02 * np.linalg.norm(tau_c)


# -- fault 7: OSQP "solved inaccurate" taken as solved ---------------------------------------


def test_osqp_status_mapping():
    from radopt.status import SolveStatus, status_from_osqp

    assert status_from_osqp("solved") is SolveStatus.OPTIMAL
    assert status_from_osqp("solved inaccurate") is SolveStatus.INACCURATE
    assert status_from_osqp("maximum iterations reached") is SolveStatus.NOT_CONVERGED
    assert status_from_osqp("primal infeasible") is SolveStatus.INFEASIBLE
    assert status_from_osqp("solved inaccurate") is not SolveStatus.OPTIMAL


def test_osqp_allocation_cut_short_is_not_optimal(monkeypatch):
    # OSQP stopped after few iterations returns "maximum iterations reached" or, a few
    # iterations later, "solved inaccurate" (within 10x its tolerances); neither is optimal.
    osqp = pytest.importorskip("osqp")
    import radopt.allocation.osqp_backend as ob
    from radopt.allocation import make_allocator, problem_from_spacecraft

    prob = problem_from_spacecraft(load_spacecraft(SC_FILE))
    # |b| = 1.1 in scaled units: above the small-request shortcut, so OSQP itself solves it
    tau = 1.1 * np.array([4e-6, -3e-6, 2e-6])
    raw: list[str] = []
    solve = osqp.OSQP.solve

    def spy(self, *a, **k):
        res = solve(self, *a, **k)
        raw.append(str(res.info.status))
        return res

    monkeypatch.setattr(osqp.OSQP, "solve", spy)
    settings = dict(ob.SETTINGS)
    seen = set()
    for it in range(1, 61):
        monkeypatch.setattr(ob, "SETTINGS", dict(settings, max_iter=it))
        raw.clear()
        r = make_allocator(prob, "osqp").solve(tau)
        seen.update(s for s in raw if s != "solved")
        # a cut-short solve that the backend does not redo (a cold retry may still solve it)
        # must not be reported optimal
        if raw and raw[-1] != "solved":
            assert r.status.value != "optimal", (it, raw, r.status)
    # the scan really produced both kinds of early stop
    assert "solved inaccurate" in seen and "maximum iterations reached" in seen
