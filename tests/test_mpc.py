"""Closed loop: convergence, limits, fallbacks, logs cut short, failures, CLI keys."""

import dataclasses
import json
import os
from pathlib import Path

import numpy as np
import pytest

from radopt.cli import main
from radopt.dynamics.quaternion import quat_from_axis_angle
from radopt.mpc.runner import run_closed_loop, summarize_log
from radopt.mpc.scenario import load_scenario
from radopt.spacecraft.loader import PROBLEMS_DIR

# CI runs slow scenarios in a short form; RADOPT_SHORT=0 runs the long form.
SHORT = os.environ.get("RADOPT_SHORT", "1") != "0"

HOLD = PROBLEMS_DIR / "hold_srp.toml"
ARCSEC = np.pi / 180 / 3600


def oracle(path, duration_s):
    """A shipped scenario with the controllers on the true state and tuned for it (NMPC
    current weights 1e-3 / 1e-2, torque-MPC w_tau 1e3): the controller-vs-model figures of
    docs/mpc.md. The shipped files fly on the MEKF with gentler weights (docs/estimation.md)."""
    sc = load_scenario(path, duration_s=duration_s, estimator="truth")
    nm = dataclasses.replace(sc.nmpc, w_current=1e-3, w_current_rate=1e-2)
    return dataclasses.replace(sc, nmpc=nm, torque=dataclasses.replace(sc.torque, w_tau=1e3))


def oracle_hold(duration_s):
    """hold_srp on the truth with the oracle tuning (see oracle)."""
    return oracle(HOLD, duration_s)


def offset_hold(duration_s, offset_arcsec=20.0):
    """hold_srp starting 20 arcsec off about (1, 1, 1): a small-angle capture."""
    sc = oracle_hold(duration_s)
    x0 = sc.x0.copy()
    x0[:4] = quat_from_axis_angle([1, 1, 1], offset_arcsec * ARCSEC)
    return dataclasses.replace(sc, x0=x0, hold_window_s=(duration_s / 2, duration_s))


@pytest.mark.parametrize("controller", ["pd", "torque", "full"])
def test_small_angle_hold_converges(controller):
    sc = offset_hold(160.0)
    run = run_closed_loop(sc, controller, progress=False)
    assert run.pointing_arcsec[0] == pytest.approx(20.0, rel=1e-6)
    # settles from 20 arcsec to below 1 arcsec over the second half, against SRP and mismatch
    assert run.summary["pointing_max_arcsec"] < 1.0
    assert run.summary["fallbacks"] == 0
    # the plant really differs from the controller's model (mismatch on purpose)
    assert sc.plant_params.force_gain == 1.1 and sc.controller_params.force_gain == 1.0


@pytest.mark.parametrize("controller", ["torque", "full"])
def test_limits_hold_in_closed_loop(controller):
    # the slew saturates the actuators: dT, current and power limits must still hold
    sc = oracle(PROBLEMS_DIR / "slew_settle.toml", 60.0)
    run = run_closed_loop(sc, controller, progress=False)
    assert np.abs(run.dT_K).max() <= sc.nmpc.dT_max_K * (1 + 1e-3)
    assert np.abs(run.u).max() <= sc.nmpc.current_max_A * (1 + 1e-9)
    assert run.power_W.max() <= sc.nmpc.power_max_W * (1 + 0.02)
    assert run.power_W.max() > 0.5 * sc.nmpc.power_max_W  # the limit was actually reached


def test_forced_failure_falls_back_and_completes(tmp_path):
    sc = dataclasses.replace(offset_hold(60.0), force_failure_steps=(10, 11, 12, *range(30, 45)))
    run = run_closed_loop(sc, "full", tmp_path, progress=False)
    fb = run.fallback
    assert len(fb) == 3 + 15 and run.summary["fallbacks"] == 18
    assert {f["used"] for f in fb[:3]} == {"shifted_plan"}
    # a streak longer than the 10-step plan ends on the PD baseline
    assert fb[-1]["used"] == "baseline"
    assert len(run.t_s) == 61
    assert run.summary["fallback_reasons"] == {"exception": 18}


def test_log_cut_short_still_summarises(tmp_path):
    sc = offset_hold(40.0)
    run = run_closed_loop(sc, "torque", tmp_path, progress=False)
    full = summarize_log(tmp_path / "log.jsonl")
    assert full["steps"] == 40
    assert full["pointing_rms_arcsec"] == pytest.approx(
        run.summary["pointing_rms_arcsec"], rel=1e-9
    )
    text = (tmp_path / "log.jsonl").read_text()
    cut = tmp_path / "cut.jsonl"
    cut.write_text(text[: int(len(text) * 0.6)])  # ends mid-line, as after a crash
    part = summarize_log(cut)
    assert 0 < part["steps"] < 40
    assert part["scenario"] == "hold_srp" and part["controller"] == "torque"


@pytest.mark.parametrize("controller", ["torque", "full"])
def test_failed_pairs_mid_run_are_survived(controller):
    sc = offset_hold(120.0, offset_arcsec=5.0)
    plusx = [0, 1, 2, 3]  # the whole +x face, then one more pair
    sc = dataclasses.replace(sc, failures=tuple((20.0, i) for i in plusx) + ((50.0, 9),))
    run = run_closed_loop(sc, controller, progress=False)
    assert np.all(run.u[20:, plusx] == 0.0) and np.all(run.u[50:, 9] == 0.0)
    assert run.summary["pointing_max_arcsec"] < 5.0
    assert np.all(np.isfinite(run.x))


def test_cli_mpc_json(tmp_path, capsys):
    rc = main(
        [
            "mpc",
            str(HOLD),
            "--controller",
            "torque",
            "--duration",
            "30",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    for k in (
        "controller",
        "steps",
        "pointing_rms_arcsec",
        "pointing_max_arcsec",
        "fallbacks",
        "peak_power_W",
        "max_abs_dT_K",
    ):
        assert k in d
    assert set(d["solve_time_ms"]) >= {"median", "p95", "max"}
    assert d["controller"] == "torque" and d["steps"] == 30
    for f in ("summary.json", "log.jsonl", "run.npz", "closed_loop.png"):
        assert (tmp_path / f).exists()


def _spinners() -> set[str]:
    """Processes running the bench's CPU-bound loop ("while True: pass"), by /proc entry."""
    out = set()
    for p in Path("/proc").glob("[0-9]*"):
        try:
            if b"while True: pass" in (p / "cmdline").read_bytes():
                out.add(p.name)
        except OSError:  # gone while we looked
            pass
    return out


def test_cli_bench_and_compare(capsys, tmp_path, monkeypatch):
    """radopt bench mpc and compare-controllers with every flag in one run, ~25 s: the IPOPT
    controller's set-up is most of it (its exact Hessian), the rest a few steps of each."""
    monkeypatch.chdir(tmp_path)  # compare-controllers writes under results/ without --out
    # few steps: the JSON keys and the ordering the benchmark exists to show (docs/mpc.md:
    # IPOPT on the same NLP takes ~20x the RTI step); the first step is left out of medians.
    # One run exercises every flag (the set-up of the IPOPT controller alone takes ~25 s)
    png = tmp_path / "sweep.png"
    before = _spinners()  # another job on the machine may run such a loop: not ours
    # a 3-interval horizon: IPOPT's exact Hessian of the 10-interval NLP takes ~40 s to build
    # (the full NMPC's compiled stage is the same library at every horizon)
    short = tmp_path / "hold_h3.toml"
    text = HOLD.read_text()
    assert "[nmpc]\nhorizon = 10\n" in text
    short.write_text(text.replace("[nmpc]\nhorizon = 10\n", "[nmpc]\nhorizon = 3\n"))
    flags = "--steps 3 --ipopt-steps 3 --busy 1 --horizons 3,6 --sweep-steps 3 --loop-steps 4"
    rc = main(
        ["bench", "mpc", "--file", str(short), *flags.split(), "--dense-max-horizon", "3"]
        + ["--plot", str(png), "--json"]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    # --horizons, --sweep-steps, --dense-max-horizon and --plot: the sweep's points, the
    # skipped dense horizon, the exponent from the points and the figure
    sw = d["horizon_sweep"]
    assert sw["horizons"] == [3, 6] and sw["steps"] == 3
    assert [p["horizon"] for p in sw["structured"]] == [3, 6]
    assert sw["dense"][1] == {"horizon": 6, "skipped": True}
    assert all(p["steps"] == 2 for p in sw["structured"])  # 3 flown, the first left out
    t3, t6 = (p["step_median_ms"] for p in sw["structured"])
    assert sw["structured_exponent"] == pytest.approx(np.log(t6 / t3) / np.log(2.0))
    assert "dense_exponent" not in sw  # one dense point only
    assert all(p["step_max_ms"] >= p["step_median_ms"] for p in sw["structured"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the closed-loop medians
    for k in ("full_nmpc_median_ms", "ipopt_median_ms", "torque_mpc_median_ms"):
        assert np.isfinite(d[k]) and d[k] > 0
    # --busy: the full NMPC timed again beside one CPU-bound process, which is gone after
    b = d["busy_machine"]
    assert b["n_busy"] == 1 and b["steps"] == 3
    assert b["busy_over_idle"] == pytest.approx(b["busy_median_ms"] / b["idle_median_ms"])
    assert b["busy_paced_over_idle"] == pytest.approx(
        b["busy_paced_median_ms"] / b["idle_paced_median_ms"]
    )
    assert _spinners() - before == set()  # the bench's own spinners are gone
    assert d["full_nmpc_steps"] == 2 and d["ipopt_steps"] == 2
    # --loop-steps: the in-loop run (4 flown, the first left out) and its ratio to the tight one
    assert d["full_nmpc_in_loop_steps"] == 3 and np.isfinite(d["full_nmpc_in_loop_median_ms"])
    assert d["full_nmpc_in_loop_over_tight"] == pytest.approx(
        d["full_nmpc_in_loop_median_ms"] / d["full_nmpc_median_ms"], rel=1e-12
    )
    assert d["ipopt_median_ms"] > d["full_nmpc_median_ms"]
    assert d["ipopt_over_full_nmpc"] == pytest.approx(
        d["ipopt_median_ms"] / d["full_nmpc_median_ms"], rel=1e-12
    )
    rc = main(["compare-controllers", str(HOLD), "--duration", "3", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert [r["controller"] for r in d["controllers"]] == ["full", "torque", "pd"]


def test_cli_bad_controller(capsys):
    rc = main(["mpc", str(HOLD), "--controller", "wheels"])
    err = capsys.readouterr().err
    assert rc == 2 and "--controller must be one of full, full-dense, full-ipopt, torque, pd" in err


@pytest.mark.slow
def test_hold_srp_target():
    # the 20 min scenario (CI: its first 3 min) with the mismatches on, full NMPC
    sc = oracle_hold(180.0 if SHORT else None)
    run = run_closed_loop(sc, "full", progress=False)
    assert run.summary["fallbacks"] == 0
    # docs/mpc.md: 0.0007 arcsec RMS over the 20 min (measured 0.00070); the first 3 min,
    # which hold the initial transient (max 0.008 arcsec), measure 0.0018: bounds within 3x
    assert run.summary["pointing_rms_arcsec"] <= (0.005 if SHORT else 0.002)


def test_cli_bench_busy_must_be_a_count(capsys):
    # a negative count used to pass (truthy: no process started, "n_busy": -2 reported)
    assert main(["bench", "mpc", "--busy", "-2"]) == 2  # argparse's one-line error
    assert "--busy" in capsys.readouterr().err
    from radopt.mpc.bench import bench_mpc
    from radopt.mpc.scenario import load_scenario

    with pytest.raises(ValueError, match="busy.*>= 0, got -2"):
        bench_mpc(load_scenario("hold_srp", duration_s=4.0), busy=-2)
