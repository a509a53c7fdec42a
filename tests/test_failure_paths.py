"""Failure paths that hold (issue "Failure paths that hold"): each test reproduces one way a
run could fail silently, crash with a traceback or report a wrong number, and checks that it
now ends with a clear one-line message and a result marked as what it is."""

import dataclasses
import json

import numpy as np
import pytest

from radopt.cli import main
from radopt.errors import InputError, PlantError
from radopt.spacecraft.loader import DEFAULT_SPACECRAFT, PROBLEMS_DIR

HOLD = PROBLEMS_DIR / "hold_srp.toml"
CVODES_NOISE = ("t + h = t", "Illegal value for t", "CVode", "daeF failed", "right-hand side")


@pytest.fixture(scope="module")
def hold_model():
    from radopt.dynamics.model import AttitudeModel
    from radopt.spacecraft.loader import load_spacecraft

    return AttitudeModel(load_spacecraft(DEFAULT_SPACECRAFT), actuator="thermal")


def _short_hold(duration_s=3.0, **replace):
    from radopt.mpc.scenario import load_scenario

    sc = load_scenario(HOLD, duration_s=duration_s)
    return dataclasses.replace(sc, **replace) if replace else sc


def _absurd_disturbance():
    """A 1e300 N m disturbance torque: past the declared range (Disturbances refuses it from
    a file or from code), set behind the check to reach the plant's own failure path."""
    from radopt.scenario import Disturbances

    with pytest.raises(InputError, match=r"disturbances.torque_const_Nm: each component"):
        Disturbances(torque_const_Nm=(1e300, 0.0, 0.0))
    d = Disturbances()
    object.__setattr__(d, "torque_const_Nm", np.array([1e300, 0.0, 0.0]))
    return d


# --- 1: the plant never fails silently ---------------------------------------------------------


@pytest.mark.parametrize(
    "case",
    ["torque_1e300", "rate_1e3", "inertia_1e300"],
)
def test_plant_failure_raises_plant_error_quietly(hold_model, case, capfd):
    """CVODES returned the initial state unchanged ("t + h = t") at a 1e300 N m torque, and
    raised raw RuntimeErrors at a 1e3 rad/s rate or a 1e300 inertia; now each is a PlantError
    naming what happened, and nothing of CVODES's own chatter reaches stderr."""
    from radopt.dynamics.plant import Plant

    p = hold_model.nominal_params()
    x0 = hold_model.initial_state(np.array([1.0, 0, 0, 0]), np.zeros(3), p.sink_temperature_K)
    if case == "torque_1e300":
        p = p.with_(torque_const_Nm=np.array([1e300, 0.0, 0.0]))
    elif case == "rate_1e3":
        x0 = hold_model.layout.with_rate(x0, np.array([1e3, 0.0, 0.0]))
    else:
        p = p.with_(inertia_kgm2=np.full(3, 1e300))
    plant = Plant(hold_model, p, dt_s=1.0)
    with pytest.raises(PlantError, match="plant integration failed") as ei:
        plant.step(x0, np.zeros(hold_model.nu))
    assert "\n" not in str(ei.value)
    err = capfd.readouterr().err
    assert not any(s in err for s in CVODES_NOISE), err


def test_closed_loop_plant_failure_is_a_failed_run(tmp_path):
    """The run reported 0.0 arcsec pointing and exit 0 while the plant stood still."""
    from radopt.mpc.runner import run_closed_loop

    sc = _short_hold(disturbances=_absurd_disturbance())
    run = run_closed_loop(sc, "pd", tmp_path / "o", progress=False)
    s = run.summary
    assert s["status"] == "plant_failed"
    assert "plant integration failed" in s["error"] and "t = 0" in s["error"]
    assert s["pointing_rms_arcsec"] is None and s["pointing_max_arcsec"] is None
    assert s["steps"] == 0
    on_disk = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert on_disk["status"] == "plant_failed"


def test_cli_mpc_plant_failure_one_line_exit_1(tmp_path, monkeypatch, capfd):
    import radopt.mpc.scenario as scen

    real = scen.load_scenario
    monkeypatch.setattr(
        scen,
        "load_scenario",
        lambda *a, **k: dataclasses.replace(real(*a, **k), disturbances=_absurd_disturbance()),
    )
    out = tmp_path / "o"
    code = main(["mpc", str(HOLD), "--controller", "pd", "--duration", "3", "--out", str(out)])
    cap = capfd.readouterr()
    assert code == 1
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("radopt: error:"), cap.err
    assert "plant integration failed" in lines[0]
    assert "0 arcsec" not in cap.out
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "plant_failed"


def test_cli_simulate_plant_failure_one_line_exit_1(tmp_path, monkeypatch, capfd):
    import radopt.dynamics.open_loop as ol

    real = ol.load_open_loop

    def load(*a, **k):
        prob = real(*a, **k)
        return dataclasses.replace(
            prob, disturbances=_absurd_disturbance(), commands=prob.commands[:3]
        )

    monkeypatch.setattr(ol, "load_open_loop", load)
    code = main(["simulate", "open_loop_step", "--out", str(tmp_path / "s"), "--json"])
    cap = capfd.readouterr()
    assert code == 1
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "plant integration failed" in lines[0], cap.err
    assert "interval 0 (t = 0 s)" in lines[0]
    s = json.loads(cap.out)
    assert s["status"] == "plant_failed" and s["steps"] == 0
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["status"] == "plant_failed"


# --- 2: non-finite figures never break the JSON ----------------------------------------------


def _one_pair_spacecraft(tmp_path):
    text = DEFAULT_SPACECRAFT.read_text()
    head, first = text.split("[[actuators]]")[:2]
    lines = first.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("pairs = ["))
    act = "\n".join(lines[: start + 2] + ["]"])  # the face's first pair only
    f = tmp_path / "one_pair.toml"
    f.write_text(head + "[[actuators]]" + act + "\n")
    return f


def test_allocate_json_with_rank_loss_is_whole_and_null_flagged(capsys):
    """With only pairs 0 and 1 left, condition_number = inf killed the JSON half-way."""
    failed = ",".join(str(i) for i in range(2, 24))
    code = main(["allocate", "--torque=0,0,1e-9", "--failed", failed, "--json"])
    out = capsys.readouterr().out
    d = json.loads(out)  # whole
    assert code in (0, 1)
    c = d["controllability"]
    assert c["rank"] < 3
    assert c["condition_number"] is None and c["condition_number_infinite"] is True


def test_geometry_json_of_a_rank_deficient_spacecraft(tmp_path, capsys):
    """A one-pair spacecraft reported condition_number 1.0 (one singular value of three)."""
    f = _one_pair_spacecraft(tmp_path)
    assert main(["geometry", "--spacecraft", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["condition_number"] is None and d["condition_number_infinite"] is True
    assert main(["geometry", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["condition_number"] > 1 and d["condition_number_infinite"] is False


def test_emit_json_safety_net_replaces_nonfinite_and_writes_whole(capsys):
    from radopt.cli import emit_json as _emit_json

    _emit_json({"a": float("inf"), "b": [1.0, float("nan")], "c": {"d": -float("inf")}})
    d = json.loads(capsys.readouterr().out)
    assert d == {
        "a": None,
        "a_nonfinite": "inf",
        "b": [1.0, None],
        "c": {"d": None, "d_nonfinite": "-inf"},
    }
    with pytest.raises(TypeError):
        _emit_json({"ok": 1, "bad": object()})
    assert capsys.readouterr().out == ""  # nothing half-written


# --- 3: failures, rank and lost directions are reported; all failed still flies -----------

Z_PAIRS = (0, 1, 4, 5, 8, 9, 12, 13, 16, 17, 18, 19, 20, 21, 22, 23)  # every pair with z torque


@pytest.mark.parametrize("controller", ["pd", "torque"])
def test_closed_loop_with_every_pair_failed_continues_degraded(controller):
    """The PD backup's set_failed raised "all 24 pairs are failed" (exit 2, no summary).
    Under the truth estimator (the supervisor is told of a TED fault when it happens: with
    the estimator a fault monitor has to find them first, tests/test_fdir.py)."""
    from radopt.mpc.runner import run_closed_loop

    sc = _short_hold(failures=tuple((0.0, i) for i in range(24)))
    sc = dataclasses.replace(sc, estimator=dataclasses.replace(sc.estimator, type="truth"))
    run = run_closed_loop(sc, controller, None, progress=False)
    s = run.summary
    assert s["steps"] == 3 and s["status"] == "degraded"
    assert s["failures"]["failed_pairs"] == list(range(24))
    assert s["failures"]["rank"] == 0 and len(s["failures"]["lost_directions"]) == 3
    assert np.all(run.u == 0.0)


def test_closed_loop_rank_two_names_the_lost_axis(tmp_path, monkeypatch, capsys):
    """With z lost the run finished at 200 arcsec RMS and nothing said an axis was gone.
    The truth estimator: its supervisor is told of the failures when they happen."""
    import radopt.mpc.scenario as scen

    real = scen.load_scenario
    fails = tuple((1.0, i) for i in Z_PAIRS)
    monkeypatch.setattr(
        scen,
        "load_scenario",
        lambda *a, **k: dataclasses.replace(
            real(*a, **{**k, "estimator": "truth"}), failures=fails
        ),
    )
    out = tmp_path / "o"
    assert main(["mpc", str(HOLD), "--controller", "pd", "--duration", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "status degraded" in text and "rank 2" in text and "[+0.000, +0.000, +1.000]" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "degraded"
    assert s["failures"]["rank"] == 2 and s["failures"]["failed_pairs"] == list(Z_PAIRS)
    assert np.allclose(np.abs(s["failures"]["lost_directions"]), [[0, 0, 1]])


# --- 4: unreachable OCP targets answer at once; IPOPT options are checked; time limit -----


def _ocp_file(tmp_path, shipped: str, *edits: tuple[str, str], name="edited.toml"):
    text = (PROBLEMS_DIR / f"{shipped}.toml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    f = tmp_path / name
    f.write_text(text)
    (tmp_path / "spacecraft").mkdir(exist_ok=True)
    (tmp_path / "spacecraft" / "cubesat_3u.toml").write_text(DEFAULT_SPACECRAFT.read_text())
    return f


def test_spinup_100rpm_in_10s_is_infeasible_at_once():
    """The reviewer's case (the file reader now caps rate_rpm, so the problem is built here)."""
    import time

    from radopt.ocp import load_ocp, solve_ocp
    from radopt.ocp.problem import RPM
    from radopt.status import SolveStatus

    p = load_ocp(PROBLEMS_DIR / "spinup_4rpm.toml")
    p = dataclasses.replace(p, w_target_radps=np.array([0, 0, 100 * RPM]), max_time_s=10.0)
    t0 = time.perf_counter()
    res = solve_ocp(p)
    assert time.perf_counter() - t0 < 2.0
    assert res.status is SolveStatus.INFEASIBLE and res.iterations == 0
    assert "max_time_s = 10 s is below the bang-bang bound 2704 s" in res.diagnosis[0]


@pytest.mark.parametrize(
    ("rpm", "max_time", "bound"),
    [("50.0", "10.0", 1352.3), ("4.0", "1e-9", 108.2), ("4.0", "100.0", 108.2)],
)
def test_unreachable_spinup_answers_at_once_naming_the_limit(tmp_path, capfd, rpm, max_time, bound):
    """100 RPM in 10 s (or any time below 0.02 T_guess) gave a 22-line CasADi traceback."""
    import time

    f = _ocp_file(
        tmp_path,
        "spinup_4rpm",
        ("rate_rpm = 4.0", f"rate_rpm = {rpm}"),
        ("max_time_s = 3600.0", f"max_time_s = {max_time}"),
    )
    t0 = time.perf_counter()
    code = main(["solve", str(f), "--out", str(tmp_path / "o"), "--json"])
    assert time.perf_counter() - t0 < 5.0
    cap = capfd.readouterr()
    assert code == 1 and "Traceback" not in cap.err
    d = json.loads(cap.out)
    assert d["status"] == "infeasible" and d["iterations"] == 0 and d["final_time_s"] is None
    msg = d["diagnosis"][0]
    assert f"max_time_s = {float(max_time):g} s is below the bang-bang bound" in msg
    assert f"{bound:.4g} s" in msg and "2.58e-05 N m" in msg
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "infeasible"


@pytest.mark.parametrize(
    ("line", "key", "words"),
    [
        ("max_itr = 1000", "solver.max_itr", "not an IPOPT option; did you mean 'max_iter'?"),
        ('mu_strategy = "bogus"', "solver.mu_strategy", "not a valid setting"),
        ("tol = -1.0", "solver.tol", "not a valid setting"),
        ("warm_start_init_point = true", "solver.warm_start_init_point", "wrong type"),
    ],
)
def test_solver_options_are_checked_by_name_and_value(tmp_path, capfd, line, key, words):
    f = _ocp_file(tmp_path, "spinup_4rpm", ("max_iter = 1000", line))
    code = main(["solve", str(f), "--out", str(tmp_path / "o"), "--json"])
    cap = capfd.readouterr()
    assert code == 2 and cap.out == ""  # IPOPT's option documentation stays off stdout
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and f"edited.toml: {key}: " in lines[0] and words in lines[0]


@pytest.mark.parametrize("how", ["option", "cli"])
def test_time_limit_is_not_converged_with_a_clear_message(tmp_path, capfd, how):
    extra = [] if how == "option" else ["--time-limit", "1e-3"]
    edit = ("max_iter = 1000", "max_wall_time_s = 1e-3") if how == "option" else ("", "")
    small = [('actuator = "thermal"', 'actuator = "ideal"'), ("intervals = 30", "intervals = 8")]
    f = _ocp_file(tmp_path, "slew_90deg", edit, *small)
    code = main(["solve", str(f), "--out", str(tmp_path / "o"), "--json", *extra])
    d = json.loads(capfd.readouterr().out)
    assert code == 1
    assert d["status"] == "failed" and d["solver_status"].startswith("Maximum_Wall")
    assert len(d["diagnosis"]) == 1
    assert d["diagnosis"][0].startswith("time limit reached (not_converged): IPOPT stopped")


def test_time_limit_argument_is_validated(capsys):
    assert main(["solve", "slew_90deg", "--time-limit", "nan"]) == 2
    assert "--time-limit" in capsys.readouterr().err


# --- 8: a null manoeuvre answers at once with T = 0 ----------------------------------------


@pytest.mark.parametrize("angle", ["0.0", "360.0"])
def test_null_slew_is_optimal_at_t_zero(tmp_path, capfd, angle):
    """0 and 360 deg slews "solved" in 2.40 s, the artificial lower bound 0.02 T_guess."""
    f = _ocp_file(tmp_path, "slew_90deg", ("angle_deg = 90.0", f"angle_deg = {angle}"))
    code = main(["solve", str(f), "--out", str(tmp_path / "o"), "--json"])
    d = json.loads(capfd.readouterr().out)
    assert code == 0
    assert d["status"] == "solved" and d["solver_status"] == "not_needed: null manoeuvre"
    assert d["final_time_s"] == 0.0 and d["iterations"] == 0
    assert "null manoeuvre" in d["diagnosis"][0]
    assert d["resim"]["final_attitude_error_arcsec"] == pytest.approx(0.0, abs=1e-6)


# --- 7: damaged logs are summarised with a count; `radopt summarize`; SIGTERM ---------------


def _row(k, **over):
    r = {
        "step": k,
        "t_s": float(k + 1),
        "pointing_arcsec": 0.5 * (k + 1),
        "w_radps": [0.0, 0.0, 0.0],
        "max_abs_dT_K": 0.1,
        "power_W": 0.001 * (k + 1),
        "solve_time_ms": 0.3,
        "status": "optimal",
        "fallback": None,
    }
    r.update(over)
    return json.dumps(r)


def _damaged_log(tmp_path):
    header = json.dumps(
        {"header": True, "scenario": "s", "controller": "pd", "dt_s": 1.0, "hold_window_s": [0, 99]}
    )
    lines = [
        header,
        _row(0),
        '{"step": 1, "t_s": 2.0, "pointi',  # damaged mid-file (a crash, then a restart)
        _row(2),
        "[1, 2, 3]",  # not an object
        "42",
        json.dumps({"step": 4, "t_s": 5.0}),  # incomplete
        _row(5, fallback="late"),
        _row(6, pointing_arcsec="n/a"),  # a value of the wrong type
        _row(7),
        '{"step": 8, "t_s"',  # cut at the end
    ]
    f = tmp_path / "log.jsonl"
    f.write_text("\n".join(lines))
    return f


def test_summarize_log_skips_and_counts_damaged_lines_and_keeps_going(tmp_path):
    """It dropped everything after the first damaged line without a count and raised
    AttributeError / KeyError on a non-object or incomplete row."""
    from radopt.mpc.run_log import summarize_log

    s = summarize_log(_damaged_log(tmp_path))
    assert s["steps"] == 4  # rows 0, 2, 5, 7
    assert s["skipped_lines"] == 6
    assert s["scenario"] == "s" and s["fallbacks"] == 1
    assert s["pointing_max_arcsec"] == pytest.approx(4.0)
    assert s["peak_power_W"] == pytest.approx(0.008)


def test_summarize_log_of_a_log_without_rows(tmp_path):
    from radopt.mpc.run_log import summarize_log

    f = tmp_path / "log.jsonl"
    f.write_text("garbage\n")
    s = summarize_log(f)
    assert s["steps"] == 0 and s["skipped_lines"] == 1 and s["pointing_rms_arcsec"] is None


def test_cli_summarize(tmp_path, capsys):
    f = _damaged_log(tmp_path)
    assert main(["summarize", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["steps"] == 4 and d["skipped_lines"] == 6
    assert main(["summarize", str(f)]) == 0
    out = capsys.readouterr().out
    assert "4 steps" in out and "6 damaged or incomplete line(s) skipped" in out
    assert main(["summarize", str(tmp_path / "missing.jsonl")]) == 2
    assert "missing.jsonl" in capsys.readouterr().err


def _radopt_cmd():
    import sys
    from pathlib import Path

    exe = Path(sys.executable).with_name("radopt")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "radopt.cli"]


def test_sigterm_ends_mpc_like_sigint_with_a_summary(tmp_path):
    """SIGTERM killed the run without a summary; now it takes SIGINT's path: the steps done
    are summarised, log.jsonl stays whole and the exit status is 143."""
    import signal
    import subprocess
    import time

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*_radopt_cmd(), "mpc", str(HOLD), "--controller", "pd", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    log = out / "log.jsonl"
    try:
        while proc.poll() is None:  # the event: four rows logged
            if log.exists() and log.read_text().count("\n") >= 4:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before the signal"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1].startswith("radopt: interrupted (SIGTERM)")
    lines = log.read_text().splitlines()
    rows = [json.loads(ln) for ln in lines]  # every line whole
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    steps = [r for r in rows if not (r.get("header") or r.get("end"))]
    assert 0 < s["steps"] < 1200 and s["steps"] == len(steps)
    assert rows[-1]["end"] and rows[-1]["status"] == "interrupted"  # the log says how it ended
    assert not (out / ".radopt.lock").exists()


def test_sigterm_in_process_returns_143_and_restores_the_handler(monkeypatch, capsys):
    import os
    import signal

    import radopt.cli as cli
    import radopt.cli.problems

    before = signal.getsignal(signal.SIGTERM)

    def work(args):
        os.kill(os.getpid(), signal.SIGTERM)
        return 0

    monkeypatch.setattr(radopt.cli.problems, "cmd_problems_list", work)
    assert cli.main(["problems", "list"]) == 143
    assert "interrupted (SIGTERM)" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) == before


# --- 5: one run per output folder ----------------------------------------------------------


@pytest.fixture
def live_pid():
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        yield proc.pid
    finally:
        proc.kill()
        proc.wait()


@pytest.mark.parametrize(
    "argv",
    [
        ["mpc", str(HOLD), "--controller", "pd", "--duration", "2"],
        ["compare-controllers", str(HOLD), "--duration", "2"],
        ["solve", "slew_90deg"],
        ["simulate", "open_loop_step"],
    ],
    ids=["mpc", "compare-controllers", "solve", "simulate"],
)
def test_a_folder_in_use_is_refused(tmp_path, capsys, live_pid, argv):
    """Two runs into one --out silently lost one run's outputs or interleaved two logs."""
    out = tmp_path / "o"
    out.mkdir()
    (out / ".radopt.lock").write_text(f"{live_pid}\n")
    assert main([*argv, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "in use by another radopt run" in err[0]
    assert f"pid {live_pid}" in err[0] and str(out) in err[0]
    assert sorted(p.name for p in out.iterdir()) == [".radopt.lock"]  # nothing written


def test_a_stale_lock_is_taken_over_and_released(tmp_path):
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "o"
    out.mkdir()
    (out / ".radopt.lock").write_text(f"{dead.pid}\n")
    assert main(["mpc", str(HOLD), "--controller", "pd", "--duration", "2", "--out", str(out)]) == 0
    assert (out / "summary.json").exists() and not (out / ".radopt.lock").exists()


def test_only_one_of_many_concurrent_takers_gets_the_lock(tmp_path):
    import threading

    from radopt.outdir import OutDirInUse, acquire, release

    got, refused = [], []
    barrier = threading.Barrier(8)

    def take():
        barrier.wait()
        try:
            got.append(acquire(tmp_path / "o"))
        except OutDirInUse:
            refused.append(1)

    threads = [threading.Thread(target=take) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 1 and len(refused) == 7
    release(got[0])
    assert not (tmp_path / "o" / ".radopt.lock").exists()


# --- 6: plots and summaries survive runs without data ----------------------------------------


def test_every_step_failing_still_plots_and_summarises(tmp_path):
    """Every primary step raised: the median step time is None and the plot text crashed."""
    from radopt.mpc.runner import run_closed_loop

    sc = _short_hold(force_failure_steps=(0, 1, 2))
    run = run_closed_loop(sc, "pd", tmp_path / "o", progress=False)
    s = run.summary
    assert s["fallbacks"] == 3 and s["solve_time_ms"]["median"] is None
    assert (tmp_path / "o" / "closed_loop.png").stat().st_size > 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["steps"] == 3


def test_zero_step_run_plots_and_summarises(tmp_path, capsys):
    """A duration shorter than the interval (the library takes it as given) crashed in
    matplotlib; the CLI rejects it (--duration 0, 0.4, nan) naming the argument."""
    from radopt.mpc.runner import run_closed_loop

    sc = dataclasses.replace(_short_hold(), duration_s=0.4)
    run = run_closed_loop(sc, "pd", tmp_path / "o", progress=False)
    assert run.summary["steps"] == 0 and run.summary["solve_time_ms"]["median"] is None
    assert (tmp_path / "o" / "closed_loop.png").exists()
    for bad in ("0", "0.4", "nan"):
        assert main(["mpc", "hold_srp", "--duration", bad, "--out", str(tmp_path / "x")]) == 2
        assert "--duration" in capsys.readouterr().err


def test_plot_run_with_none_figures(tmp_path):
    from radopt.mpc.plots import plot_run
    from radopt.mpc.runner import run_closed_loop

    sc = _short_hold(duration_s=2.0)
    run = run_closed_loop(sc, "pd", None, progress=False)
    s = dict(run.summary)
    s.update(pointing_rms_arcsec=None, pointing_max_arcsec=None, peak_power_W=None)
    s["solve_time_ms"] = {"median": None, "p95": None, "max": None}
    run.summary = s
    run.solve_ms = np.full_like(run.solve_ms, np.nan)
    assert plot_run(run, sc, tmp_path)[0].exists()


def test_ocp_plan_that_the_plant_cannot_fly_is_failed_not_solved(tmp_path, monkeypatch):
    import radopt.ocp.solve as solve
    from radopt.ocp import load_ocp
    from radopt.status import SolveStatus

    def boom(p, T, U):
        raise PlantError("interval 3 (t = 1 s): plant integration failed over ...")

    monkeypatch.setattr(solve, "resimulate", boom)
    f = _ocp_file(
        tmp_path,
        "slew_90deg",
        ('actuator = "thermal"', 'actuator = "ideal"'),
        ("intervals = 30", "intervals = 8"),
    )
    res = solve.solve_ocp(load_ocp(f))
    assert res.status is SolveStatus.FAILED and res.outcome == "failed"
    assert res.diagnosis[0].startswith("re-simulation on the plant failed: interval 3")


def test_library_summary_writer_is_strict_json_and_whole(tmp_path):
    """summary.json writers (runner, open loop, OCP, design) share radopt.jsonio.write_json:
    a non-finite figure becomes null plus a flag, never a bare NaN that strict readers refuse."""
    import numpy as np

    from radopt.jsonio import write_json

    p = write_json(tmp_path / "summary.json", {"a": float("nan"), "b": [1.0, np.inf], "c": 2})

    def refuse(name):
        raise ValueError(name)

    d = json.loads(p.read_text(), parse_constant=refuse)
    assert d == {"a": None, "a_nonfinite": "nan", "b": [1.0, None], "c": 2}
    assert [f.name for f in tmp_path.iterdir()] == ["summary.json"]  # no temporary left


def test_interrupt_wrapped_by_c_code_is_delivered_as_the_interrupt():
    """A SIGINT/SIGTERM raised inside a CasADi callback can come out as SystemError (NumPy's
    DM conversion had the interrupt set): the guard delivers it as the interruption."""
    import signal

    from radopt.signals import InterruptGuard

    def c_code():
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt as exc:
            raise SystemError("returned a result with an exception set") from exc

    with pytest.raises(KeyboardInterrupt), InterruptGuard():
        c_code()
    with pytest.raises(SystemError), InterruptGuard():  # no signal: the error stays itself
        raise SystemError("a real one")


def test_deferred_signals_hold_an_interrupt_until_the_block_ends():
    """A signal inside deferred_signals() lets the block finish, then arrives as itself (the
    runner writes a log row and counts its step inside one: the log never outruns the
    summary, which a SIGTERM between the two once did on a fresh clone)."""
    import os
    import signal

    from radopt.signals import deferred_signals

    done = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGINT)
            done.append("after the signal, still inside")
    assert done == ["after the signal, still inside"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_sigterm_that_escapes_the_guard_unwrapped_is_still_sigterm():
    """A SIGTERM landing while the guard's own handler is installed but outside the guarded
    block's exception path (in __enter__ after the handler is set, or in __exit__ before it is
    restored) escaped as a plain KeyboardInterrupt: the CLI exited 130 instead of 143 (seen
    once in a full suite run). The guard's handler now raises Terminated for SIGTERM."""
    import signal

    from radopt.signals import InterruptGuard, Terminated, install_sigterm, restore_sigterm

    previous = install_sigterm()
    g = InterruptGuard()
    try:
        g.__enter__()  # the handler is in place; no `with`, so no __exit__ sees the signal
        with pytest.raises(KeyboardInterrupt) as term:  # caught either way: a clean failure
            signal.raise_signal(signal.SIGTERM)
        assert isinstance(term.value, Terminated), type(term.value)
    finally:
        g.__exit__(None)
        restore_sigterm(previous)
    with pytest.raises(KeyboardInterrupt) as e:  # SIGINT stays a plain KeyboardInterrupt
        g.__enter__()
        try:
            signal.raise_signal(signal.SIGINT)
        finally:
            g.__exit__(None)
    assert not isinstance(e.value, Terminated)


def test_sigterm_swallowed_inside_a_step_still_stops_the_run(tmp_path, monkeypatch, capsys):
    """A SIGTERM whose Terminated is swallowed inside a controller step (as SWIG's conversion
    of a CasADi call turns it into an error a fallback then catches) once let the run fly on
    to the end and exit 0 (seen on a loaded CI machine); the loop now checks each step."""
    import signal

    from radopt import signals
    from radopt.mpc import torque_level

    real = torque_level.PDController.step
    calls = []

    def step(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:
            try:  # the handler's work, as when the signal lands inside C code: SIGTERM
                signals.raise_terminated(signal.SIGTERM, None)  # now ignored, Terminated...
            except BaseException:
                pass  # ...swallowed below the Python layer
        return real(self, *a, **k)

    monkeypatch.setattr(torque_level.PDController, "step", step)
    out = tmp_path / "o"
    code = main(["mpc", str(HOLD), "--controller", "pd", "--duration", "20", "--out", str(out)])
    assert code == 143
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps"] < 5  # stopped at once, not at 20


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--horizons", "abc"], "--horizons: expected whole numbers"),
        (["--horizons", "0"], "--horizons: each must be in 2 .. 200, got 0"),
        (["--horizons", "10,-5"], "--horizons: each must be in 2 .. 200, got -5"),
        (["--plot", "sweep.png"], "--plot draws the horizon sweep: give --horizons too"),
    ],
)
def test_bench_horizons_and_plot_are_checked_before_any_benchmark(argv, needle, capsys):
    """--horizons 0 once reached CasADi (a traceback), abc a bare ValueError (exit 1), and
    --plot without a sweep was ignored; each is now a one-line error naming the option."""
    assert main(["bench", "mpc", "--steps", "2", *argv]) == 2
    assert needle in capsys.readouterr().err
