"""The compiled route of the OCP (radopt.ocp.structured): same derivatives, same optimum.

The structured Jacobian and Hessian are compared with CasADi's own at a random point (the
thermal split interpreted, so no compiler is needed and no library is built), the optimum of
both routes on a short ideal-actuator problem (compiled: a small library, ~1 s to build), the
fallback without a compiler and the switches that select the reference route.
"""

import json

import casadi as ca
import numpy as np
import pytest

from radopt.cli import main
from radopt.compiled import find_compiler
from radopt.errors import InputError
from radopt.ocp import load_ocp, solve_ocp
from radopt.ocp.structured import interval_derivatives, nlp_derivative_functions
from radopt.ocp.transcription import build, time_guess_s
from radopt.spacecraft.loader import PROBLEMS_DIR

IDEAL = """
[problem]
name = "ideal_c"
actuator = "ideal"
objective = "min_time"
[maneuver]
type = "slew"
axis = [0.3, 0.2, 1.0]
angle_deg = 60.0
[limits]
torque_max_Nm = [2e-5, 2e-5, 1e-5]
margin = 0.0
[grid]
intervals = 12
substeps = 2
method = "{method}"
[solver]
{solver}
[disturbances]
srp = false
"""


def ideal(tmp_path, method="multiple_shooting", solver=""):
    f = tmp_path / f"ideal_{method}.toml"
    f.write_text(IDEAL.format(method=method, solver=solver))
    return load_ocp(f)


def _dense(a) -> np.ndarray:
    return np.asarray(ca.densify(a).full())


def _compare_with_casadi(p, compiled: bool, quiescent: bool = True):
    """Largest error of the structured jac_g and hess_lag against CasADi's, relative."""
    d = interval_derivatives(p, compiled=compiled)
    tr = build(p, time_guess_s(p), quiescent=quiescent)
    fs = nlp_derivative_functions(p, tr, d)
    o = tr.opti
    lam_f = ca.MX.sym("lam_f")
    J_ref = ca.Function("J", [o.x], [ca.jacobian(o.g, o.x)])
    H_ref = ca.Function(
        "H",
        [o.x, lam_f, o.lam_g],
        [ca.triu(ca.hessian(lam_f * o.f + ca.dot(o.lam_g, o.g), o.x)[0])],
    )
    rng = np.random.default_rng(3)
    x0 = np.asarray(o.debug.value(o.x, o.initial())).ravel()
    x0 = x0 + 0.05 * rng.standard_normal(x0.size)
    lam = rng.standard_normal(o.g.size1())
    _, J = fs["jac_g"](x0, [])
    H = fs["hess_lag"](x0, [], 0.7, lam)
    Jr, Hr = _dense(J_ref(x0)), _dense(H_ref(x0, 0.7, lam))
    assert H.sparsity().is_triu()
    eJ = np.abs(_dense(J) - Jr).max() / np.abs(Jr).max()
    eH = np.abs(_dense(H) - Hr).max() / np.abs(Hr).max()
    return d, eJ, eH


def test_thermal_split_derivatives_equal_casadi():
    # the split (rigid body | pair-separable vanes, through the stage torques) is exact
    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    p = p.with_(intervals=4, substeps=1)
    d, eJ, eH = _compare_with_casadi(p, compiled=False, quiescent=False)
    assert d.route == "thermal split" and not d.compiled
    assert eJ < 1e-12 and eH < 1e-12, (eJ, eH)


@pytest.mark.parametrize("method", ["multiple_shooting", "collocation"])
def test_direct_derivatives_equal_casadi(tmp_path, method):
    d, eJ, eH = _compare_with_casadi(ideal(tmp_path, method), compiled=False)
    assert d.route == "direct"
    assert eJ < 1e-12 and eH < 1e-12, (eJ, eH)


def test_compiled_and_uncompiled_routes_reach_the_same_optimum(tmp_path, monkeypatch):
    if find_compiler()[0] is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("RADOPT_CACHE", str(tmp_path / "cache"))
    p = ideal(tmp_path)
    a = solve_ocp(p)  # compiled by default
    b = solve_ocp(p, compiled=False)
    assert a.derivatives == "compiled" and b.derivatives == "casadi"
    assert a.outcome == b.outcome == "solved"
    assert abs(a.final_time_s / b.final_time_s - 1) < 1e-8
    assert np.abs(a.u - b.u).max() < 1e-5 * np.abs(b.u).max()
    assert list((tmp_path / "cache" / "ocp").glob("*.so"))  # the library is in the cache
    # a second solve loads it: no second library, same optimum
    c = solve_ocp(p)
    assert len(list((tmp_path / "cache" / "ocp").glob("*.so"))) == 1
    assert c.final_time_s == a.final_time_s


def test_no_compiler_falls_back_to_interpreted_derivatives(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("RADOPT_CACHE", str(tmp_path / "cache"))
    p = ideal(tmp_path)
    a = solve_ocp(p)
    assert a.derivatives == "interpreted"
    assert any("no C compiler" in n for n in a.notes), a.notes
    assert not (tmp_path / "cache" / "ocp").exists() or not list(
        (tmp_path / "cache" / "ocp").glob("*.so")
    )
    b = solve_ocp(p, compiled=False)
    assert abs(a.final_time_s / b.final_time_s - 1) < 1e-8


def test_problem_key_and_cli_flag_select_the_uncompiled_route(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("RADOPT_CACHE", str(tmp_path / "cache"))
    assert ideal(tmp_path).solver.compiled is True
    p = ideal(tmp_path, solver="compiled = false")
    assert p.solver.compiled is False and "compiled" not in p.solver.options  # not an IPOPT option
    assert solve_ocp(p).derivatives == "casadi"
    with pytest.raises(InputError, match=r"ideal_multiple_shooting\.toml.*compiled.*'yes'"):
        ideal(tmp_path, solver='compiled = "yes"')
    f = tmp_path / "ideal_multiple_shooting.toml"
    f.write_text(IDEAL.format(method="multiple_shooting", solver=""))
    import radopt.ocp

    seen = []

    def recording(prob, **kw):
        res = solve_ocp(prob, **kw)
        seen.append(res.derivatives)
        return res

    monkeypatch.setattr(radopt.ocp, "solve_ocp", recording)
    for flags, word in (([], "compiled"), (["--uncompiled"], "casadi")):
        if word == "compiled" and find_compiler()[0] is None:
            word = "interpreted"
        out = tmp_path / f"o{len(flags)}"
        rc = main(["solve", str(f), *flags, "--json", "--out", str(out)])
        d = json.loads(capsys.readouterr().out)
        assert rc == 0 and d["status"] == "solved"
        assert seen[-1] == word, (flags, seen)
        assert d["derivatives"] == word  # summary.json / --json say which route ran


def test_structured_route_that_does_not_fit_is_reported_as_casadi(tmp_path, monkeypatch):
    # an NLP the structured functions do not cover runs on CasADi's derivatives: the result
    # must say so (derivatives "casadi" and a note), not claim the compiled route
    import radopt.ocp.solve as solve_mod

    def refuse(*a, **k):
        raise ValueError("an interval input mixes decision variables")

    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))  # interpreted: no library built
    monkeypatch.setattr(solve_mod, "nlp_derivative_functions", refuse)
    a = solve_ocp(ideal(tmp_path))
    assert a.outcome == "solved"
    assert a.derivatives == "casadi" and a.to_dict()["derivatives"] == "casadi"
    assert any("CasADi's own derivatives were used" in n for n in a.notes), a.notes
