"""Structured NMPC ("full-ms"): the same QP as the dense FullNMPC, the same closed loop."""

import dataclasses

import numpy as np
import pytest

from radopt.dynamics.quaternion import quat_from_axis_angle
from radopt.mpc.nmpc import FullNMPC
from radopt.mpc.nmpc_structured import StructuredNMPC, screened_daqp
from radopt.mpc.runner import make_controller, run_closed_loop
from radopt.mpc.scenario import load_scenario

ARCSEC = np.pi / 180 / 3600


@pytest.fixture(scope="module")
def pair():
    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=5)
    args = (sc.model, sc.controller_params, nm)
    return sc, FullNMPC(*args, control_dt_s=sc.dt_s), StructuredNMPC(*args, control_dt_s=sc.dt_s)


def _point(sc, d, seed=0, spread=3.0, offset_arcsec=20.0, dT_K=0.3):
    """A first step off the plan: 20 arcsec off, vanes off equilibrium, a random plan."""
    rng = np.random.default_rng(seed)
    lay = sc.model.layout
    x = sc.x0.copy()
    x[lay.q] = quat_from_axis_angle([1, 1, 1], offset_arcsec * ARCSEC)
    x[lay.T_a] += rng.normal(0, dT_K, sc.model.n_pairs)
    x[lay.T_b] += rng.normal(0, dT_K, sc.model.n_pairs)
    v_prev = rng.normal(0, spread, d.nu)
    P = np.concatenate([x, [1, 0, 0, 0], [0, 0, 0], [1.0], v_prev, [1e-9, -2e-9, 3e-10]])
    lb, ub = d._bounds()
    v0 = np.clip(rng.normal(0, spread, d.H * d.nu), lb, ub)
    return v0, P, lb, ub


def _dense_solution(d, v0, P, lb, ub):
    Hm, f, A, bl, bu = d.condensed_qp(v0, P, lb, ub)
    dv, status, _ = screened_daqp(Hm, f, A, bl, bu, screen=None)
    assert status.usable
    return dv, (Hm, f, A, bl, bu)


def test_condensed_qp_from_stages_is_the_dense_qp(pair):
    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d)
    dv_d, qd = _dense_solution(d, v0, P, lb, ub)
    qs = s.condensed_qp(v0, P, lb, ub)
    for a, b in zip(qd, qs, strict=True):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(a).max()))
    dv_s, status, info = screened_daqp(*qs, screen=0.5)  # screened rows: same solution
    assert status.usable and np.abs(dv_s - dv_d).max() < 1e-8
    # this point has active bounds or constraints: the structured step cannot take the
    # unconstrained Riccati solution, and falls back to the constrained QP
    assert s.riccati_step(v0, P, lb, ub)[0] is None
    info = {}
    v, st = s._rti_step(v0, P, lb, ub, info)
    assert st.usable and np.abs(v - np.clip(v0 + dv_d, lb, ub)).max() < 1e-8


def test_riccati_step_is_the_dense_solution_when_nothing_is_active(pair):
    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d, seed=1, spread=0.05, offset_arcsec=0.2, dT_K=0.001)
    dv_d, _ = _dense_solution(d, v0, P, lb, ub)
    dv_s, info = s.riccati_step(v0, P, lb, ub)
    assert dv_s is not None, info
    assert np.abs(dv_s - dv_d).max() < 1e-8 * max(1.0, np.abs(dv_d).max())


def test_hpipm_qp_is_the_dense_solution(pair):
    import casadi as ca

    if not ca.has_conic("hpipm"):
        pytest.skip("casadi without HPIPM")
    sc, d, _ = pair
    s = StructuredNMPC(
        sc.model,
        sc.controller_params,
        dataclasses.replace(sc.nmpc, horizon=5),
        control_dt_s=sc.dt_s,
        qp="hpipm",
    )
    v0, P, lb, ub = _point(sc, d)
    dv_d, _ = _dense_solution(d, v0, P, lb, ub)
    dv_h, _, _ = s.structured_qp_solve(v0, P, lb, ub)
    assert np.abs(dv_h - dv_d).max() < 1e-8


def test_closed_loop_matches_the_dense_nmpc():
    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    ms = make_controller(sc, "full-ms")
    assert isinstance(ms, StructuredNMPC) and ms.name == "full-ms"
    runs = {c: run_closed_loop(sc, c, progress=False) for c in ("full", "full-ms")}
    a, b = (runs[c].summary for c in ("full", "full-ms"))
    assert b["fallbacks"] == 0
    for key in ("pointing_rms_arcsec", "pointing_max_arcsec"):
        assert b[key] == pytest.approx(a[key], rel=0.10)
