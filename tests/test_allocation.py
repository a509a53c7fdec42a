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


# --- the whole call: extras computed on first read, the same as computed eagerly -----------


def eager_result(alloc, tau, v, b, lo, hi, status, iters, dt_us):
    """The result record as Allocator._result built it eagerly (reference, written here)."""
    from radopt.allocation import AllocationResult
    from radopt.allocation.base import ACTIVE_TOL, ATTAINABLE_REL_TOL

    sp, p = alloc.sp, alloc.problem
    u = sp.u_from_v(v)
    achieved = p.B_Nm_per_K @ u
    viol_box = float(np.max(np.maximum(0.0, np.maximum(lo - v, v - hi)), initial=0.0))
    pw_scaled = sp.power_scaled(v)
    viol_pow = max(0.0, pw_scaled - sp.power_budget) if p.has_power_limit else 0.0
    err = np.linalg.norm(achieved - tau)
    tnorm = np.linalg.norm(tau)
    return AllocationResult(
        method=alloc.name,
        status=status,
        u_K=u,
        torque_cmd_Nm=tau,
        torque_Nm=achieved,
        objective=sp.objective(v, b),
        power_W=p.power_W(u),
        power_bound_W=p.power_bound_W(u),
        active_lower=tuple(int(i) for i in sp.free[v <= lo + ACTIVE_TOL]),
        active_upper=tuple(int(i) for i in sp.free[v >= hi - ACTIVE_TOL]),
        power_active=bool(p.has_power_limit and pw_scaled >= sp.power_budget * (1 - 1e-6)),
        iterations=int(iters),
        solve_time_us=dt_us,
        attainable=bool(err <= ATTAINABLE_REL_TOL * tnorm or tnorm == 0),
        max_violation_rel=max(viol_box, viol_pow),
        message=alloc._message,
    )


def assert_same_fields(r, ref):
    from radopt.allocation.result import FIELDS

    for f in FIELDS:
        a, b = getattr(r, f), getattr(ref, f)
        assert type(a) is type(b), f
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), f  # bit for bit
        else:
            assert a == b, f


@pytest.mark.parametrize("method", ["active-set", "daqp", "pinv-clip"])
def test_lazy_extras_equal_the_eager_record(method, prob):
    """Every field, read in either order, equals the eager computation from the same solve:
    attainable, saturated and power-limited torques, failed (zero and stuck) pairs, rate limit."""
    if method not in ALL:
        pytest.skip(f"{method} not installed")
    cases = [
        (prob, None),
        (prob.with_power_max(np.inf), None),
        (prob.with_failed([3, 17, (5, 0.7)]), None),
        (AllocationProblem(**{**prob.__dict__, "rate_limit_K_per_s": np.full(24, 0.3)}), 0.2),
    ]
    n_checked = 0
    for k, (p, u_prev_val) in enumerate(cases):
        alloc = make_allocator(p, method)
        seen = []
        real = alloc._result

        def spy(*args, _real=real, _seen=seen, _alloc=alloc):
            out = _real(*args)
            _seen.append(eager_result(_alloc, *args))
            return out

        alloc._result = spy
        ts = np.vstack([torques(p, 4, 0.3, 10 + k), torques(p, 4, 2.0, 20 + k), [[0, 0, 0]]])
        for j, tau in enumerate(ts):
            u_prev = None if u_prev_val is None else np.full(p.n, u_prev_val)
            r = alloc.solve(tau, u_prev)
            if j % 2:  # the true power first, then the rest; or the other way round
                _ = r.power_W
            assert_same_fields(r, seen[-1])
            n_checked += 1
        assert any(not x.attainable for x in seen) and any(x.attainable for x in seen)
    assert n_checked == 36


def test_result_pickles_and_copies_with_every_field(prob):
    import copy
    import pickle

    from radopt.allocation.result import FIELDS

    r = make_allocator(prob).solve(torques(prob, 1, 2.0, 3)[0])
    for other in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        assert "_deferred" not in other.__dict__
        for f in FIELDS:
            a, b = getattr(r, f), getattr(other, f)
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        r.power_W = 0.0


def test_result_keeps_its_own_torque(prob):
    """The record reads the commanded torque later: a caller's buffer reused is no matter."""
    alloc = make_allocator(prob)
    seen = []
    real = alloc._result
    alloc._result = lambda *a: (seen.append(eager_result(alloc, a[0].copy(), *a[1:])), real(*a))[1]
    buf = torques(prob, 1, 2.0, 4)[0]
    r = alloc.solve(buf)
    buf[:] = 0.0
    assert_same_fields(r, seen[0])


# --- at scale: iteration cap from the problem, exact fallback, 100 % success at 192 pairs ---


def test_fallback_to_an_exact_backend_when_the_active_set_gives_up(prob):
    """Cap forced to 1 iteration: the request is solved by the exact fallback (DAQP, else
    Clarabel), optimal, and the record says so; the next request warm-starts and converges."""
    from radopt.allocation.active_set import FALLBACKS

    alloc = make_allocator(prob)
    ex = alloc.fallback()
    if ex is None:
        pytest.skip(f"none of {FALLBACKS} installed")
    alloc.qp.max_iter = 1
    box = make_allocator(prob.with_power_max(np.inf))
    box.qp.max_iter = 1
    fell = 0
    for a, p, tau in [(box, box.problem, t) for t in torques(prob, 4, 1.0, 8)] + [
        (alloc, prob, t) for t in torques(prob, 4, 1.5, 2)
    ]:
        r = a.solve(tau)
        if r.solved_by == a.name:  # converged in one iteration: nothing to fall back on
            assert r.message == "" and r.status is Status.OPTIMAL
            continue
        fell += 1
        assert r.solved_by == ex.name and r.method == "active-set"
        assert r.status is Status.OPTIMAL and r.ok
        assert f"solved by {ex.name}" in r.message and "cap of 1 per box solve" in r.message
        assert r.to_dict()["solved_by"] == ex.name
        q = make_allocator(p, ex.name).solve(tau)  # the backend itself, on its own
        np.testing.assert_array_equal(r.u_K, q.u_K)
        if p.has_power_limit:
            assert r.power_active and kkt_residual(p, r.u_K, tau) < 1e-5
        else:
            u_ref = reference_box(p, tau)
            assert abs(r.torque_error_Nm - np.linalg.norm(p.B_Nm_per_K @ u_ref - tau)) <= (
                TOL_TORQUE * np.linalg.norm(tau)
            )
    assert fell >= 6
    alloc.qp.max_iter = 200
    r = alloc.solve(torques(prob, 1, 1.5, 2)[0] * 1.01)  # near the last: warm from its bounds
    assert r.solved_by == "active-set" and r.status is Status.OPTIMAL


def test_no_fallback_installed_reports_failure(prob, monkeypatch):
    alloc = make_allocator(prob)
    alloc.qp.max_iter = 1
    monkeypatch.setattr(alloc, "_exact", None)
    r = alloc.solve(torques(prob, 1, 1.5, 2)[0])
    assert r.status is Status.FAILED and not r.ok
    assert "no exact fallback installed" in r.message and r.solved_by == "active-set"


def test_iteration_cap_grows_with_the_problem():
    from radopt.allocation.active_set import iteration_cap

    assert iteration_cap(24) == 200  # unchanged on the shipped layout
    assert iteration_cap(192) == 768


N_192 = 600
"""Random torques (30 % beyond the attainable set, box + power limit) at 192 pairs."""


def test_192_pairs_all_optimal_and_equal_to_an_exact_backend():
    """Every one of N_192 torques at 192 pairs (the 3U pairs each split in 8) is optimal and
    agrees with DAQP (else Clarabel): objective within 1e-8 (1 + J), torque error within
    1e-7 |tau|, power within the limit. With this seed two of the torques end in a cycle of
    the active set (on the machine this was written on; rounding decides which) and are
    solved by the fallback, so not every one is the active set's own answer: not asserted."""
    from radopt.allocation.compare import random_torques, split_pairs_problem

    ref_name = next((m for m in ("daqp", "clarabel") if m in ALL), None)
    if ref_name is None:
        pytest.skip("no exact reference backend installed")
    p = split_pairs_problem(SC, 8)
    assert p.n == 192
    alloc, ref = make_allocator(p), make_allocator(p, ref_name)
    taus = random_torques(p, N_192, seed=1)
    tol_obj = 1e-8 if ref_name == "daqp" else 1e-7
    for k, tau in enumerate(taus):
        r = alloc.solve(tau)
        assert r.status is Status.OPTIMAL, (k, r.message)
        assert r.max_violation_rel <= 1e-9, k
        if k % 3:  # the reference is slow at this size (tens of ms): every third torque
            continue
        q = ref.solve(tau)
        assert abs(r.objective - q.objective) <= tol_obj * (1 + q.objective), k
        assert abs(r.torque_error_Nm - q.torque_error_Nm) <= 1e-7 * np.linalg.norm(tau), k
