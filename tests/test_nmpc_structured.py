"""The full NMPC ("full", stage-wise): the same QP as the dense route, the same closed loop."""

import dataclasses
import json

import numpy as np
import pytest

from radopt.dynamics.quaternion import quat_from_axis_angle
from radopt.mpc.base import Reference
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
    ref = Reference(np.array([1.0, 0, 0, 0]), np.zeros(3))
    P = d.nlp_parameters(x, ref, v_prev, [1e-9, -2e-9, 3e-10])  # the dense NLP's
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


@pytest.mark.parametrize("name, duration_s", [("hold_srp", 60.0), ("slew_settle", 40.0)])
def test_closed_loop_matches_the_dense_nmpc(name, duration_s):
    """The full NMPC and its dense reference route fly the same loop (the same QP each step:
    Riccati on the hold, the condensed QP with active power/current rows on the slew)."""
    sc = load_scenario(name, duration_s=duration_s, estimator="truth")
    ms = make_controller(sc, "full")
    assert isinstance(ms, StructuredNMPC) and ms.name == "full"
    runs = {c: run_closed_loop(sc, c, progress=False) for c in ("full-dense", "full")}
    a, b = (runs[c].summary for c in ("full-dense", "full"))
    assert a["fallbacks"] == b["fallbacks"] == 0
    for key in ("pointing_rms_arcsec", "pointing_max_arcsec", "peak_power_W"):
        assert b[key] == pytest.approx(a[key], rel=1e-6)
    u_a, u_b = runs["full-dense"].u, runs["full"].u
    assert np.abs(u_a - u_b).max() <= 1e-6 * np.abs(u_a).max()


# -- the Riccati interior point, the factored recursion, the compiled stage -------------------


@pytest.mark.parametrize("seed", [0, 2])
def test_interior_point_qp_is_the_dense_solution(pair, seed):
    """The Riccati interior point (qp "ipm") against DAQP on the dense condensed QP, from
    points with active bounds and constraints; and with two failed pairs (held at 0)."""
    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d, seed=seed)
    dv_d, (Hm, f, A, bl, bu) = _dense_solution(d, v0, P, lb, ub)
    n = f.size
    active = np.sum((np.abs(dv_d - bl[:n]) < 1e-9) | (np.abs(dv_d - bu[:n]) < 1e-9))
    active += np.sum((np.abs(A @ dv_d - bl[n:]) < 1e-9) | (np.abs(A @ dv_d - bu[n:]) < 1e-9))
    assert active > 0  # the point exercises the inequalities
    dv_i, status, info = s.ipm_solve(v0, P, lb, ub)
    assert status.usable and info["qp_iterations"] > 1
    assert np.abs(dv_i - dv_d).max() < 1e-8 * max(1.0, np.abs(dv_d).max())


def test_interior_point_holds_failed_pairs_at_zero():
    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=5)
    args = (sc.model, sc.controller_params, nm)
    d, s = FullNMPC(*args, control_dt_s=sc.dt_s), StructuredNMPC(*args, control_dt_s=sc.dt_s)
    for c in (d, s):
        c.set_failed([3, 7])
    v0, P, lb, ub = _point(sc, d, seed=5)
    dv_d, _ = _dense_solution(d, v0, P, lb, ub)
    dv_i, status, _ = s.ipm_solve(v0, P, lb, ub)
    assert status.usable
    assert np.all(dv_i.reshape(5, -1)[:, [3, 7]] == 0.0)  # exactly: eliminated, not penalised
    assert np.abs(dv_i - dv_d).max() < 1e-8 * max(1.0, np.abs(dv_d).max())


def test_factored_riccati_is_the_plain_recursion(pair):
    """riccati_solve (potrf/trtri, factor once, solve for any gradient) against the plain
    Cholesky recursion, for the stage gradient and for a random one (the IPM's corrector)."""
    sc, d, s = pair
    v0, P, _, _ = _point(sc, d, seed=3)
    b = s._evaluate_stages(v0, P)
    dv1, dx1 = s.riccati_solve(b)
    dv2, dx2 = s.riccati_solve_generic(b)
    assert np.abs(dv1 - dv2).max() < 1e-10 * max(1.0, np.abs(dv2).max())
    assert np.abs(dx1 - dx2).max() < 1e-10 * max(1.0, np.abs(dx2).max())
    rng = np.random.default_rng(0)
    g = {k: rng.normal(size=b[k].shape) for k in ("qx", "qp", "rv")}
    fac = s.riccati_factor(b)
    dv3, _ = s.riccati_rhs(fac, g["qx"], g["qp"], g["rv"])
    dv4, _ = s.riccati_solve_generic({**b, **g})
    assert np.abs(dv3 - dv4).max() < 1e-10 * max(1.0, np.abs(dv4).max())
    # and the dynamics: dx_k+1 = A_k dx_k + B_k dv_k, dx_0 = 0
    assert np.all(dx1[0] == 0)
    for k in range(s.H - 1):
        assert np.allclose(dx1[k + 1], b["A"][k] @ dx1[k] + b["B"][k] @ dv1[k], atol=1e-12)


def test_long_horizon_takes_the_interior_point_and_matches_daqp():
    """Above horizon 20 ("auto") an active constraint goes to the Riccati interior point; its
    step equals DAQP's on the condensed QP of the same stage blocks."""
    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=24)
    s = StructuredNMPC(sc.model, sc.controller_params, nm, control_dt_s=sc.dt_s)
    assert s._constrained_route() == "ipm"
    v0, P, lb, ub = _point(sc, s, seed=0)
    info: dict = {}
    v, status = s._rti_step(v0, P, lb, ub, info)
    assert status.usable and info["qp_riccati"] != "optimal" and info["qp_iterations"] > 1
    qp = s.condensed_qp(v0, P, lb, ub)
    dv_d, st_d, _ = screened_daqp(*qp, screen=None)
    assert st_d.usable
    v_d = np.clip(v0 + dv_d, lb, ub)
    assert np.abs(v - v_d).max() < 1e-8 * max(1.0, np.abs(v_d).max())


def test_compiled_stage_equals_the_virtual_machine_and_is_shared_across_tunings(tmp_path):
    """The C stage gives the CasADi VM's numbers; another weight reuses the same library
    (weights are inputs) and still reaches the QP (its condensed QP is the dense route's)."""
    import os

    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=4)
    args = (sc.model, sc.controller_params)
    vm = StructuredNMPC(*args, nm, control_dt_s=sc.dt_s, codegen=False)
    cg = StructuredNMPC(*args, nm, control_dt_s=sc.dt_s, codegen=True)
    if not cg.compiled:
        pytest.skip("no C compiler")
    assert not vm.compiled
    v0, P, _, _ = _point(sc, vm, seed=4)
    b_vm, b_cg = vm._evaluate_stages(v0, P), cg._evaluate_stages(v0, P)
    for k in b_vm:
        a, c = np.asarray(b_vm[k]), np.asarray(b_cg[k])
        assert np.allclose(a, c, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max())), k
    libs = sorted(os.listdir(os.path.dirname(cg.stage_library)))
    nm2 = dataclasses.replace(nm, w_rate=0.37, w_current=2e-3)
    cg2 = StructuredNMPC(*args, nm2, control_dt_s=sc.dt_s, codegen=True)
    assert cg2.stage_library == cg.stage_library
    assert sorted(os.listdir(os.path.dirname(cg.stage_library))) == libs
    dense = FullNMPC(*args, nm2, control_dt_s=sc.dt_s)
    v0, P, lb, ub = _point(sc, dense, seed=4)
    qd = dense.condensed_qp(v0, P, lb, ub)
    qs = cg2.condensed_qp(v0, P, lb, ub)
    for a, c in zip(qd, qs, strict=True):
        assert np.allclose(a, c, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(a).max()))


def test_no_compiler_falls_back_to_the_virtual_machine(monkeypatch, tmp_path, caplog):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("RADOPT_CACHE", str(tmp_path / "cache"))
    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=3)
    s = StructuredNMPC(sc.model, sc.controller_params, nm, control_dt_s=sc.dt_s, codegen=True)
    assert not s.compiled and s.stage_library is None
    assert "no C compiler" in s.codegen_note
    # never silent: a warning on the radopt logger and the run's summary say so
    assert any("stage function not compiled" in r.getMessage() for r in caplog.records)
    run = run_closed_loop(
        load_scenario("hold_srp", duration_s=3.0, estimator="truth"),
        s,
        progress=False,
        out_dir=tmp_path / "run",
    )
    b = run.summary["controller_build"]
    assert b["stage_compiled"] is False and "no C compiler" in b["codegen_note"]
    saved = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert saved["controller_build"] == b
    header = json.loads((tmp_path / "run" / "log.jsonl").read_text().splitlines()[0])
    assert header["controller_build"]["stage_compiled"] is False


def test_pair_structure_check_sees_a_cross_pair_term():
    import casadi as ca

    from radopt.mpc.nmpc_structured import pair_sparse

    sc = load_scenario("hold_srp", duration_s=60.0, estimator="truth")
    m = sc.model
    s = StructuredNMPC(
        m, sc.controller_params, dataclasses.replace(sc.nmpc, horizon=2), control_dt_s=sc.dt_s
    )
    assert s._pair_sparse
    x, v = ca.SX.sym("x", m.nx), ca.SX.sym("v", m.nu)
    ta = np.arange(m.nx)[m.layout.T_a]
    xn = ca.SX(x)
    xn[ta[0]] = x[ta[0]] + 0.1 * v[0]  # own pair: allowed
    assert pair_sparse(ca.jacobian(xn, ca.vertcat(x, v)).sparsity(), m)
    xn[ta[0]] = x[ta[0]] + 0.1 * v[1]  # another pair's current
    assert not pair_sparse(ca.jacobian(xn, ca.vertcat(x, v)).sparsity(), m)


# -- the scenario file: horizon as a time, codegen ----------------------------------------------


def _hold_with(tmp_path, nmpc_lines: str, name="h.toml"):
    from radopt.spacecraft.loader import DEFAULT_SPACECRAFT, PROBLEMS_DIR

    text = (PROBLEMS_DIR / "hold_srp.toml").read_text()
    assert "[nmpc]\nhorizon = 10" in text
    f = tmp_path / name
    f.write_text(text.replace("[nmpc]\nhorizon = 10", "[nmpc]\n" + nmpc_lines))
    (tmp_path / "spacecraft").mkdir(exist_ok=True)
    (tmp_path / "spacecraft" / "cubesat_3u.toml").write_text(DEFAULT_SPACECRAFT.read_text())
    return f


def test_horizon_given_as_a_time(tmp_path):
    from radopt.errors import InputError

    sc = load_scenario(_hold_with(tmp_path, "horizon_s = 30.0\ndt_s = 2.0"), duration_s=4.0)
    assert sc.nmpc.horizon == 15 and sc.nmpc.dt_s == 2.0  # 30 s of 2 s model intervals
    ctrl = make_controller(sc, "full")
    assert ctrl.H == 15
    for lines, msg in (
        ("horizon_s = 25.0\ndt_s = 2.0", r"h\.toml: nmpc\.horizon_s: .*whole number.*25"),
        ("horizon = 10\nhorizon_s = 10.0", r"nmpc\.horizon_s: give horizon .* not both"),
        ("horizon_s = 1.0", r"nmpc\.horizon_s: .*at least 2"),
        ("horizon_s = 500.0", r"nmpc\.horizon_s: 500 s is 500 intervals .* at most 200"),
    ):
        with pytest.raises(InputError, match=msg):
            load_scenario(_hold_with(tmp_path, lines), duration_s=4.0)


def test_codegen_key_selects_the_virtual_machine(tmp_path):
    sc = load_scenario(_hold_with(tmp_path, "horizon = 3\ncodegen = false"), duration_s=4.0)
    assert sc.nmpc.codegen is False
    ctrl = make_controller(sc, "full")
    assert not ctrl.compiled and ctrl.codegen_note == "codegen off"
    sc = load_scenario(_hold_with(tmp_path, "horizon = 3"), duration_s=4.0)
    assert sc.nmpc.codegen is True


def test_casadi_sqpmethod_peer_flies_the_same_loop():
    """The bench's CasADi peer (sqpmethod, one Gauss-Newton iteration a step, OSQP) on the same
    NLP: an independent QP route, the same closed loop as the Riccati/DAQP RTI."""
    sc = load_scenario("hold_srp", duration_s=12.0, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, horizon=4)
    args = (sc.model, sc.controller_params, nm)
    peer = FullNMPC(*args, mode="sqp-rti", control_dt_s=sc.dt_s)
    assert peer.name == "full-sqp-rti"
    a = run_closed_loop(sc, peer, progress=False)
    b = run_closed_loop(sc, StructuredNMPC(*args, control_dt_s=sc.dt_s), progress=False)
    assert a.summary["fallbacks"] == 0 and b.summary["fallbacks"] == 0
    assert np.abs(a.u - b.u).max() <= 1e-5 * np.abs(b.u).max()
    assert a.summary["pointing_rms_arcsec"] == pytest.approx(
        b.summary["pointing_rms_arcsec"], rel=1e-5
    )


# -- failure paths: an interior point out of iterations, a failed factorisation, no plugin ------


def test_interior_point_out_of_iterations_is_applied_only_within_the_limits(pair, monkeypatch):
    """Cut off early, the interior point's iterate still breaks linearised limits: not_converged
    (the supervisor's fallback flies), never applied as if solved; one iteration short of
    convergence it is within them: inaccurate, usable."""
    import radopt.mpc.qp_ipm as qp_ipm
    from radopt.status import SolveStatus

    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d, seed=2)
    _, st, info = s.ipm_solve(v0, P, lb, ub)
    assert st is SolveStatus.OPTIMAL and info["qp_violation"] < 1e-12
    n = info["qp_iterations"]
    full = qp_ipm.solve_stage_qp
    for max_iter, want in ((2, SolveStatus.NOT_CONVERGED), (n - 1, SolveStatus.INACCURATE)):
        monkeypatch.setattr(
            qp_ipm, "solve_stage_qp", lambda *a, m=max_iter, **k: full(*a, max_iter=m, **k)
        )
        _, st, info = s.ipm_solve(v0, P, lb, ub)
        assert st is want, (max_iter, info)
        if want is SolveStatus.NOT_CONVERGED:
            assert info["qp_violation"] > 1e-3 and not st.usable
            # in the step: the iterate is not applied (the previous plan is returned, and the
            # supervisor falls back on the status)
            monkeypatch.setattr(s, "qp_solver", "ipm")
            v, st_step = s._rti_step(v0, P, lb, ub, {})
            assert st_step is SolveStatus.NOT_CONVERGED and np.array_equal(v, v0)
            monkeypatch.setattr(s, "qp_solver", "auto")


def test_interior_point_start_outside_a_box_containing_zero(pair):
    """Increment boxes that exclude 0 (a lower bound above the linearisation point): the
    start is rolled out through the dynamics, so the solution is still the dense QP's (with
    the start's states left at 0 it was off by 1e-2 and reported optimal)."""
    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d, seed=0)
    lb2 = lb.copy()
    i = np.flatnonzero(v0[: d.nu] + 0.3 < ub[: d.nu] - 0.2)
    lb2[i] = v0[i] + 0.3  # dv_0 >= 0.3 for these pairs: 0 is outside their box
    assert i.size > 5
    dv_d, _ = _dense_solution(d, v0, P, lb2, ub)
    dv_i, status, _ = s.ipm_solve(v0, P, lb2, ub)
    assert status.usable
    assert np.abs(dv_i - dv_d).max() < 1e-8 * max(1.0, np.abs(dv_d).max())


def test_failed_riccati_factorisation_takes_the_constrained_route(pair, monkeypatch):
    sc, d, s = pair
    v0, P, lb, ub = _point(sc, d, seed=1, spread=0.05, offset_arcsec=0.2, dT_K=0.001)
    dv_d, _ = _dense_solution(d, v0, P, lb, ub)

    def singular(b):
        raise np.linalg.LinAlgError("Riccati: stage 0 Hessian not positive definite")

    monkeypatch.setattr(s, "riccati_solve", singular)
    assert s.riccati_step(v0, P, lb, ub) == (None, {"qp_riccati": "factorisation failed"})
    info: dict = {}
    v, status = s._rti_step(v0, P, lb, ub, info)
    assert status.usable and info["qp_riccati"] == "factorisation failed"
    assert np.abs(v - np.clip(v0 + dv_d, lb, ub)).max() < 1e-8 * max(1.0, np.abs(dv_d).max())


def test_auto_route_without_the_pair_structure_is_the_interior_point(pair, monkeypatch):
    # the condensed route refuses a model without the pair structure; "auto" must not pick it
    sc, d, s = pair
    assert s.H <= 20 and s._constrained_route() == "condensed"
    monkeypatch.setattr(s, "_pair_sparse", False)
    assert s._constrained_route() == "ipm" and s.build_info["constrained_qp"] == "ipm"


def test_hpipm_without_the_plugin_is_an_error(monkeypatch):
    import casadi as ca

    sc = load_scenario("hold_srp", duration_s=4.0, estimator="truth")
    monkeypatch.setattr(ca, "has_conic", lambda name: False)
    with pytest.raises(ValueError, match="qp='hpipm' needs CasADi's hpipm plugin"):
        StructuredNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s, qp="hpipm")


@pytest.mark.parametrize("qp", ["condensed", "ipm"])
def test_forced_routes_and_switches_give_the_same_step(pair, qp):
    """qp forced, riccati_first off, screening off, threads left alone: the same step as the
    default ("auto") at a point with active limits, and at one without (where the default takes
    the Riccati step and riccati_first=False the constrained QP)."""
    sc, d, s = pair
    other = StructuredNMPC(
        sc.model,
        sc.controller_params,
        dataclasses.replace(sc.nmpc, horizon=5),
        control_dt_s=sc.dt_s,
        qp=qp,
        riccati_first=False,
        screen=None,
        single_thread=False,
    )
    for kw in ({"seed": 0}, {"seed": 1, "spread": 0.05, "offset_arcsec": 0.2, "dT_K": 0.001}):
        v0, P, lb, ub = _point(sc, d, **kw)
        info_a: dict = {}
        info_b: dict = {}
        v_a, st_a = s._rti_step(v0, P, lb, ub, info_a)
        v_b, st_b = other._rti_step(v0, P, lb, ub, info_b)
        assert st_a.usable and st_b.usable
        assert "qp_riccati" not in info_b  # riccati_first=False: never tried
        assert ("qp_mu" in info_b) == (qp == "ipm")  # the forced route ran
        assert np.abs(v_a - v_b).max() < 1e-8 * max(1.0, np.abs(v_a).max()), kw
