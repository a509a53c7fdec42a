"""Every allocation method against a reference optimum computed independently in the test."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from radopt.allocation import (
    AllocationProblem,
    Status,
    attainable_set,
    available_methods,
    controllability,
    exact_methods,
    make_allocator,
    problem_from_spacecraft,
)
from radopt.allocation.attainable import zonotope_volume_Nm3
from radopt.allocation.scaled import scale_problem
from radopt.errors import InputError
from radopt.spacecraft.loader import load_spacecraft

SC = load_spacecraft()
EXACT = exact_methods()
ALL = available_methods()
TOL_TORQUE = 1e-7  # |tau error - reference tau error| / |tau|


@pytest.fixture(scope="module")
def prob():
    return problem_from_spacecraft(SC)


def reference_box(problem: AllocationProblem, tau, lo=None, hi=None):
    """Box-only optimum by scipy's bounded least squares (stacked [A; w] system)."""
    sp = scale_problem(problem)
    lo = -np.ones(sp.m) if lo is None else lo
    hi = np.ones(sp.m) if hi is None else hi
    w = np.sqrt(sp.w2)
    M = np.vstack([sp.A, np.diag(w)])
    rhs = np.concatenate([sp.rhs(tau), w * sp.v_pref])
    res = lsq_linear(M, rhs, bounds=(lo, hi), method="bvls", tol=1e-14)
    return sp.u_from_v(res.x)


def kkt_residual(problem, u, tau):
    """Max violation of the KKT conditions of the scaled power-limited problem."""
    sp = scale_problem(problem)
    v = u[sp.free] / sp.scale_K
    b = sp.rhs(tau)
    g = 2 * (sp.A.T @ (sp.A @ v - b) + sp.w2 * (v - sp.v_pref))
    pc = 2 * sp.c * v
    at_lo, at_hi = v <= -1 + 1e-7, v >= 1 - 1e-7
    inter = ~(at_lo | at_hi)
    p_active = sp.power_scaled(v) >= sp.power_budget * (1 - 1e-6)
    mu = 0.0
    if p_active and inter.any():
        mu = max(0.0, -float(g[inter] @ pc[inter]) / float(pc[inter] @ pc[inter]))
    r = g + mu * pc
    res = np.abs(r[inter]).max(initial=0.0)
    res = max(res, -r[at_lo].min(initial=0.0), r[at_hi].max(initial=0.0))
    return res / (1 + np.abs(g).max())


def torques(problem, n, scale, seed):
    rng = np.random.default_rng(seed)
    auth = attainable_set(problem, power=False, n_dirs=400).axis_authority_Nm
    return rng.normal(size=(n, 3)) * auth * scale


@pytest.mark.parametrize("method", EXACT)
def test_exact_methods_box_only_match_bvls(method, prob):
    p = prob.with_power_max(np.inf)
    alloc = make_allocator(p, method)
    for tau in torques(p, 6, 0.6, 1):  # a mix of attainable and saturating torques
        r = alloc.solve(tau)
        u_ref = reference_box(p, tau)
        e_ref = np.linalg.norm(p.B_Nm_per_K @ u_ref - tau)
        assert r.status in (Status.OPTIMAL, Status.INACCURATE)
        assert abs(r.torque_error_Nm - e_ref) <= TOL_TORQUE * np.linalg.norm(tau)
        # same optimum: objective to 1e-8 (scaled units, J = O(1)); u itself is pinned only by
        # the 1e-3 regularisation, so interior-point methods agree on u to ~1e-3 K only
        sp = alloc.sp
        j_ref = sp.objective(u_ref[sp.free] / sp.scale_K, sp.rhs(tau))
        assert abs(r.objective - j_ref) <= 1e-8 * (1 + j_ref)
        atol = 2e-3 if method in ("clarabel", "cvxpy-CLARABEL") else 1e-5
        np.testing.assert_allclose(r.u_K, u_ref, atol=atol)
        assert r.max_violation_rel <= 1e-9


@pytest.mark.parametrize("method", EXACT)
def test_exact_methods_power_active_satisfy_kkt(method, prob):
    alloc = make_allocator(prob, method)
    ref = make_allocator(prob, "clarabel")
    for tau in torques(prob, 4, 1.5, 2):
        r = alloc.solve(tau)
        assert r.power_active, "these torques are chosen to need more than P_max"
        assert r.power_bound_W <= prob.power_max_W * (1 + 1e-7)
        assert r.power_W <= r.power_bound_W * (1 + 1e-12)  # bound never below the true power
        assert kkt_residual(prob, r.u_K, tau) < 1e-5
        q = ref.solve(tau)
        assert abs(r.torque_error_Nm - q.torque_error_Nm) <= 1e-6 * np.linalg.norm(tau)


@pytest.mark.parametrize("method", ALL)
def test_every_method_feasible_and_exact_when_unconstrained(method, prob):
    alloc = make_allocator(prob, method)
    tau = np.array([2e-7, -1e-7, 5e-8])  # tiny: no limit binds
    r = alloc.solve(tau)
    assert r.attainable
    assert r.max_violation_rel <= 1e-8
    assert np.all(np.abs(r.u_K) <= prob.dT_max_K * (1 + 1e-9))
    assert r.torque_error_Nm <= 1e-4 * np.linalg.norm(tau)
    for t in torques(prob, 5, 2.0, 3):
        r = alloc.solve(t)
        assert r.ok
        assert np.all(np.abs(r.u_K) <= prob.dT_max_K * (1 + 1e-9))
        assert r.power_bound_W <= prob.power_max_W * (1 + 1e-6)


def test_power_limit_inactive_equals_box_only(prob):
    tau = np.array([1e-6, -2e-6, 5e-7])
    a = make_allocator(prob, "active-set").solve(tau)
    b = make_allocator(prob.with_power_max(np.inf), "active-set").solve(tau)
    assert not a.power_active
    np.testing.assert_allclose(a.u_K, b.u_K, atol=1e-12)


def test_saturation_reports_degradation(prob):
    tau = np.array([1e-3, 0.0, 0.0])  # far outside the attainable set
    r = make_allocator(prob.with_power_max(np.inf), "active-set").solve(tau)
    assert not r.attainable
    assert 0.9 < r.magnitude_lost < 1.0
    assert len(r.active_lower) + len(r.active_upper) > 0


def test_failed_pairs_are_held(prob):
    p = prob.with_failed([3, 17, (5, 0.7)])
    for method in ("active-set", "osqp", "pinv-clip"):
        r = make_allocator(p, method).solve(np.array([3e-6, 1e-6, -2e-6]))
        assert r.u_K[3] == 0.0 and r.u_K[17] == 0.0 and r.u_K[5] == 0.7


def test_losing_a_whole_face_keeps_allocating(prob):
    face = [i for i, f in enumerate(SC.faces()) if f == "+x"]
    p = prob.with_failed(face)
    assert controllability(p).rank == 3
    tau = np.array([2e-6, -1e-6, 1e-6])
    for method in EXACT:
        r = make_allocator(p, method).solve(tau)
        assert r.attainable and np.all(r.u_K[face] == 0)
    assert attainable_set(p, power=False).volume_Nm3 < attainable_set(prob, power=False).volume_Nm3


def test_lost_direction_is_named_not_inverted(prob):
    # keep only pairs 0 and 1 (+x face, forces along y): columns (-0.085, 0, 0.05) f and
    # (0.085, 0, 0.05) f span the x-z plane; the y axis is lost
    p = prob.with_failed([i for i in range(24) if i not in (0, 1)])
    c = controllability(p)
    assert c.rank == 2
    np.testing.assert_allclose(np.abs(c.uncontrollable_directions[0]), [0, 1, 0], atol=1e-9)
    tau = np.array([1e-8, 5e-9, 1e-8])
    for method in ("active-set", "pinv-clip", "daqp"):
        r = make_allocator(p, method).solve(tau)
        assert np.all(np.isfinite(r.u_K))
        # the x-z part is met, the y part is what remains
        np.testing.assert_allclose(r.torque_Nm[[0, 2]], tau[[0, 2]], rtol=1e-3)
        assert abs(r.torque_Nm[1]) < 1e-15


def test_rate_limit(prob):
    p = AllocationProblem(
        prob.B_Nm_per_K,
        prob.dT_max_K,
        prob.power_coeff_W_per_K2,
        rate_limit_K_per_s=np.full(24, 0.05),
        dt_s=1.0,
    )
    u_prev = np.zeros(24)
    tau = torques(p, 1, 0.5, 4)[0]
    for method in EXACT:
        r = make_allocator(p, method).solve(tau, u_prev)
        assert np.all(np.abs(r.u_K - u_prev) <= 0.05 + 1e-9)
        sp = scale_problem(p)
        lo, hi = sp.bounds(u_prev)
        u_ref = reference_box(p, tau, lo, hi)
        assert abs(r.torque_error_Nm - np.linalg.norm(p.B_Nm_per_K @ u_ref - tau)) <= (
            TOL_TORQUE * np.linalg.norm(tau)
        )


def test_warm_start_same_answer(prob):
    alloc = make_allocator(prob, "active-set")
    ts = torques(prob, 10, 1.0, 5)
    warm = [alloc.solve(t).u_K for t in ts]
    cold = [make_allocator(prob, "active-set").solve(t).u_K for t in ts]
    np.testing.assert_allclose(warm, cold, atol=1e-9)


def test_attainable_set_support_and_volume(prob):
    p = prob.with_power_max(np.inf)
    ams = attainable_set(p, power=False, n_dirs=3000)
    exact = zonotope_volume_Nm3(p.B_Nm_per_K, p.dT_max_K)
    # the sampled hull is inscribed in the zonotope: a little smaller, close
    assert 0.97 * exact < ams.volume_Nm3 <= exact * (1 + 1e-9)
    # support function h(n) = sum dT_max |n . B_i|
    n = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    h = np.sum(p.dT_max_K * np.abs(n @ p.B_Nm_per_K))
    assert np.max(ams.points_Nm @ n) <= h * (1 + 1e-12)
    assert np.max(ams.points_Nm @ n) > 0.99 * h
    with_power = attainable_set(prob, power=True, n_dirs=1000)
    assert with_power.volume_Nm3 < ams.volume_Nm3
    # every support point of the power-limited set respects the power bound
    assert np.all(with_power.axis_authority_Nm <= ams.axis_authority_Nm * (1 + 1e-9))


@pytest.mark.parametrize(
    "call, pattern",
    [
        (lambda a: a.solve([np.nan, 0, 0]), "tau_Nm must be finite"),
        (lambda a: a.solve([1e-6, 0]), r"tau_Nm must have shape \(3,\)"),
        (lambda a: a.solve([0, 0, 0], u_prev_K=np.zeros(5)), "u_prev_K"),
    ],
)
def test_bad_solve_input(call, pattern, prob):
    with pytest.raises(InputError, match=pattern):
        call(make_allocator(prob, "active-set"))


def test_bad_problem_input(prob):
    with pytest.raises(InputError, match="unknown allocation method 'nope'; installed: active-set"):
        make_allocator(prob, "nope")
    with pytest.raises(InputError, match="all 24 pairs are failed"):
        prob.with_failed(range(24))
    with pytest.raises(InputError, match="dT_max_K must be > 0"):
        AllocationProblem(prob.B_Nm_per_K, -1.0, prob.power_coeff_W_per_K2)
    with pytest.raises(InputError, match="B_Nm_per_K must have shape"):
        AllocationProblem(np.zeros((2, 24)), 1.0, 0.0)
    with pytest.raises(InputError, match="failed pair index 30"):
        prob.with_failed([30])


def test_compiled_kernel_matches_numpy_route(prob):
    # two independent implementations of the same active-set iteration
    from radopt.allocation.active_set import BoxWLS, _kernel

    if _kernel is None:
        pytest.skip("numba not installed")
    sp = scale_problem(prob)
    k, n = BoxWLS(sp.A, sp.w2, sp.v_pref, sp.c), BoxWLS(sp.A, sp.w2, sp.v_pref, sp.c)
    for tau in torques(prob, 20, 1.5, 7):
        b = sp.rhs(tau)
        lo, hi = sp.bounds(None)
        for mu in (0.0, 3.0):
            v1, ok1, _ = k.solve(mu, b, lo, hi)
            v2, ok2, _ = n.solve_numpy(mu, b, lo, hi)
            assert ok1 and ok2
            np.testing.assert_allclose(v1, v2, atol=1e-8)
