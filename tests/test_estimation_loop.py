"""The closed loop flies on the estimate: the controller never sees the truth, the run reports
knowledge beside pointing, and the report keys are the documented interface."""

from __future__ import annotations

import json

import numpy as np
import pytest

from radopt.cli import main
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario

KEYS = {
    "estimator",
    "knowledge_rms_arcsec",
    "knowledge_max_arcsec",
    "filter_sigma_arcsec",
    "nees_mean",
    "bias_error_rms_radps",
}


def test_shipped_hold_flies_on_the_mekf_and_the_controller_never_sees_the_truth(monkeypatch):
    sc = load_scenario("hold_srp", duration_s=30.0)
    assert sc.estimator.type == "mekf"
    seen = []
    from radopt.mpc import torque_level

    real = torque_level.PDController.step

    def spy(self, x, t, ref):
        seen.append((t, np.array(x)))
        return real(self, x, t, ref)

    monkeypatch.setattr(torque_level.PDController, "step", spy)
    run = run_closed_loop(sc, "pd", progress=False)
    # the PD baseline runs twice per step (primary and warm backup): every call got an
    # estimate that differs from the true state at that sample
    lay = sc.model.layout
    for t, x in seen:
        k = int(round(t / sc.dt_s))
        assert not np.allclose(lay.quaternion(x), lay.quaternion(run.x[k]), rtol=0, atol=1e-9)
    assert len(seen) == 2 * len(run.u)  # primary and warm backup, every step
    e = run.summary["estimation"]
    assert set(e) == KEYS | {"control_filter"} and e["estimator"] == "mekf"
    # what the controller was shown, against the true state: with a = q_shown, b = q_true,
    # the error rotation a* b has scalar a.b and vector a0 b_v - b0 a_v - a_v x b_v; its angle
    # is 2 atan2(|vector|, |scalar|). The controllers fly on the control filter (no latency
    # in this file, so shown = the filter's state): its reported error is this, rebuilt here
    ang = []
    for t, x in seen[::2]:
        k = int(round(t / sc.dt_s))
        a, b = lay.quaternion(x), lay.quaternion(run.x[k])
        vec = a[0] * b[1:] - b[0] * a[1:] - np.cross(a[1:], b[1:])
        ang.append(2 * np.arctan2(np.linalg.norm(vec), abs(a @ b)) * 648000 / np.pi)
    ang = np.array(ang)
    assert ang.min() > 0.01  # the state shown is never the truth
    cf = e["control_filter"]
    assert cf["total_rms_arcsec"] == pytest.approx(np.sqrt(np.mean(ang**2)), rel=1e-6)
    # the knowledge error stays the estimator's (MEKF), not what the controller was shown
    norms = np.linalg.norm(run.knowledge_arcsec, axis=1)
    assert e["knowledge_max_arcsec"] == pytest.approx(norms.max(), rel=1e-6)
    assert not np.allclose(norms, ang, rtol=1e-3)


def test_truth_override_reports_no_estimation():
    sc = load_scenario("hold_srp", duration_s=5.0, estimator="truth")
    run = run_closed_loop(sc, "pd", progress=False)
    assert run.summary["estimation"] is None and run.knowledge_arcsec is None


@pytest.mark.parametrize("estimator", ["mekf", "truth"])
def test_cli_mpc_json_has_the_estimation_keys(capsys, tmp_path, estimator):
    rc = main(
        [
            "mpc",
            "hold_srp",
            "--controller",
            "pd",
            "--duration",
            "20",
            "--estimator",
            estimator,
            "--out",
            str(tmp_path / "o"),
            "--json",
        ]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    if estimator == "truth":
        assert s["estimation"] is None
        return
    e = s["estimation"]
    assert set(e) == KEYS | {"control_filter"}  # the controllers fly on the control filter
    cf = e["control_filter"]
    assert cf["enabled"] is True and 0 < cf["los_rms_arcsec"] < 60
    assert len(e["knowledge_rms_arcsec"]) == 3 and len(e["filter_sigma_arcsec"]) == 3
    # default sensors (6/40 arcsec star tracker): a consistent filter, errors of arcsec size
    assert 0.5 < e["nees_mean"] < 10
    assert all(0.5 < v < 60 for v in e["knowledge_rms_arcsec"])
    assert all(0.5 < v < 60 for v in e["filter_sigma_arcsec"])
    rows = [json.loads(line) for line in (tmp_path / "o" / "log.jsonl").read_text().splitlines()]
    steps = [r for r in rows if not (r.get("header") or r.get("end"))]
    assert steps and all("knowledge_arcsec" in r for r in steps)
    assert rows[-1] == {"end": True, "status": "completed", "error": None, "steps": len(steps)}


def test_legacy_noise_keys_are_refused_with_the_mekf(tmp_path):
    from radopt.errors import InputError
    from radopt.problems import resolve_problem

    src = resolve_problem("hold_srp").read_text()
    f = tmp_path / "s.toml"
    f.write_text(
        src.replace(
            "[sensors.star_tracker]", "[sensors]\ndelay_steps = 2\n\n[sensors.star_tracker]"
        )
    )
    with pytest.raises(InputError, match="sensors.delay_steps"):
        load_scenario(f)


def test_scenario_keys_for_costs_and_latency_reach_the_settings(tmp_path):
    from radopt.errors import InputError
    from radopt.problems import resolve_problem

    src = resolve_problem("hold_srp").read_text()
    f = tmp_path / "s.toml"
    f.write_text(
        src.replace(
            "[nmpc]\n", "[nmpc]\ntheta_scale_arcsec = 10.0\nrate_scale_radps = 2.0e-6\n"
        ).replace("seed = 1\n", "seed = 1\ncommand_latency_s = 0.25\n")
    )
    sc = load_scenario(f)
    assert sc.nmpc.theta_scale_rad == pytest.approx(10 * np.pi / 648000, rel=1e-15)
    assert sc.nmpc.rate_scale_radps == 2.0e-6
    assert sc.command_latency_s == 0.25
    f.write_text(src.replace("seed = 1\n", "seed = 1\ncommand_latency_s = 20.0\n"))
    with pytest.raises(InputError, match="command_latency_s"):
        load_scenario(f)


def test_torque_mpc_prediction_interval_is_set_apart_from_the_control_interval():
    # a 10 Hz loop with [torque] dt_s = 1 predicts exactly as a 1 Hz loop does: same
    # prediction matrices (the horizon is 20 x 1 s whatever the control rate)
    from radopt.mpc.torque_level import TorqueMPC

    sc = load_scenario("hold_srp", duration_s=5.0)
    kw = dict(allocator="active-set", current_max_A=0.2)
    a = TorqueMPC(sc.model, sc.controller_params, 1.0, horizon=5, **kw)
    b = TorqueMPC(sc.model, sc.controller_params, 0.1, horizon=5, model_dt_s=1.0, **kw)
    c = TorqueMPC(sc.model, sc.controller_params, 0.1, horizon=5, **kw)
    np.testing.assert_array_equal(a.Phi, b.Phi)
    np.testing.assert_array_equal(a.Gam, b.Gam)
    assert not np.allclose(a.Phi, c.Phi)
