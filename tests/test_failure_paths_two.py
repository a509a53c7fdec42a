"""Failure paths, round two (issue 25): each test is named for the defect it checks and
failed before its fix."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

from radopt.campaign import load_campaign
from radopt.errors import InputError
from radopt.mpc.scenario import load_scenario
from radopt.problems import resolve_problem

HOLD = resolve_problem("hold_srp")
Path = type(HOLD)


# --- time is never bent: a command latency is a delay, at most one control interval ---------


@pytest.mark.parametrize("latency_s", [8.0, 8.567, 1.5])
def test_a_latency_past_the_control_interval_is_an_error_naming_the_key_and_the_limit(
    tmp_path, latency_s
):
    """A 5 s latency with dt_s = 1 s moved the plant 5 s on every 1 s step (122 105 arcsec in
    20 s, "status": "ok"); now it is refused, from the file and from code alike."""
    f = tmp_path / "late.toml"
    f.write_text(
        HOLD.read_text().replace("seed = 1\n", f"seed = 1\ncommand_latency_s = {latency_s}\n")
    )
    want = "problem.command_latency_s: must be <= dt_s = 1 s (a command takes effect within"
    with pytest.raises(InputError, match=r"^late\.toml: " + want.replace("(", r"\(")):
        load_scenario(f)
    sc = load_scenario(HOLD, duration_s=5.0)
    with pytest.raises(InputError, match="^" + want.replace("(", r"\(")):
        dataclasses.replace(sc, command_latency_s=latency_s)
    # a latency of one whole interval is the longest the runner flies
    assert dataclasses.replace(sc, command_latency_s=1.0).command_latency_s == 1.0


def test_the_plant_never_steps_past_its_interval():
    """apply_command held the old command for the whole latency and returned the plant that
    far ahead; a latency past dt is now a ValueError, and one of exactly dt holds the old
    command over the whole interval (one plant step of dt)."""
    from radopt.dynamics.plant import Plant
    from radopt.mpc.runner import apply_command

    sc = load_scenario(HOLD, duration_s=5.0, estimator="truth")
    plant = Plant(sc.model, sc.plant_params, dt_s=1.0)
    u0, u1 = np.full(sc.model.nu, 0.05), np.full(sc.model.nu, -0.05)
    with pytest.raises(ValueError, match="exceeds the control interval"):
        apply_command(plant, sc.x0, u0, u1, 5.0, sc.plant_params)
    held = apply_command(plant, sc.x0, u0, u1, 1.0, sc.plant_params)
    np.testing.assert_array_equal(held, plant.step(sc.x0, u0, params=sc.plant_params)[0])


def test_a_campaign_dispersing_the_latency_past_the_interval_is_refused_before_any_run(tmp_path):
    """A campaign dispersing the latency over [0, 15] s flew 153 245 arcsec as an ordinary
    run; its extreme draw now fails the scenario's check before any run (validate_draws, which
    the campaign runner calls first)."""
    from radopt.campaign.apply import validate_draws

    camp = tmp_path / "c.toml"
    camp.write_text(
        f'[campaign]\nscenario = "{HOLD}"\ncontroller = "pd"\nruns = 4\nseed = 1\n'
        'duration_s = 5.0\n\n[[dispersions]]\nkey = "problem.command_latency_s"\n'
        'dist = "uniform"\nlow = 0.0\nhigh = 15.0\n'
    )
    spec = load_campaign(camp)
    with pytest.raises(
        InputError, match=r"c\.toml: run \d+ draws .*command_latency_s: must be <= dt_s"
    ):
        validate_draws(spec, range(spec.runs))


# --- truncated normals drawn exactly in any tail -------------------------------------------


def _truncnormal_mean(mean, sigma, low, high):
    """E[X] of N(mean, sigma) on [low, high], by the Mills ratio on the log scale on the side
    the window lies: mean + sigma (phi(a) - phi(b)) / (Phi(b) - Phi(a)), a, b standardised."""
    from scipy.special import log_ndtr

    a, b = (low - mean) / sigma, (high - mean) / sigma
    sign = 1.0
    if a > 0:  # upper tail: mirror it to the lower one
        a, b, sign = -b, -a, -1.0

    def log_phi(z):
        return -0.5 * z * z - 0.5 * np.log(2 * np.pi)

    # (phi(a) - phi(b)) / (Phi(b) - Phi(a)) with everything scaled by its largest term
    num = np.exp(log_phi(a) - log_phi(b))  # phi(a) / phi(b) <= 1 for a <= b <= 0
    ratio = (
        np.exp(log_phi(b) - log_ndtr(b)) * (num - 1.0) / (1.0 - np.exp(log_ndtr(a) - log_ndtr(b)))
    )
    return mean + sign * sigma * ratio


@pytest.mark.parametrize("k_sigma", [1.0, 5.0, 10.0, -10.0])
def test_truncated_normal_draws_match_the_closed_form_mean_far_in_the_tail(k_sigma):
    """dist = "truncnormal" on a one-sigma-wide window k sigma from the mean: every draw was
    the bound beyond 8 sigma (the CDF rounds to 1); the sample mean now matches the closed
    form within 5 standard errors, and the draws fill the window."""
    from radopt.campaign.draws import truncnormal_from_uniform

    mean, sigma = 2.0, 0.5
    lo, hi = sorted((mean + k_sigma * sigma, mean + (k_sigma + np.sign(k_sigma)) * sigma))
    u = np.random.default_rng(3).uniform(size=100_000)
    x = truncnormal_from_uniform(mean, sigma, lo, hi, u)
    assert lo <= x.min() and x.max() <= hi
    assert np.unique(x).size > 99_000  # not piled on a bound
    se = x.std() / np.sqrt(x.size)
    assert abs(x.mean() - _truncnormal_mean(mean, sigma, lo, hi)) < 5 * se


@pytest.mark.parametrize(
    ("mean", "sigma", "low", "high"), [(1.0, 0.05, 1.5, 2.0), (0.0, 0.01, 5.0, 6.0)]
)
def test_the_reported_far_tail_windows_no_longer_draw_the_upper_bound(mean, sigma, low, high):
    """The two cases of the report: every run drew 2.0 and 6.0 (the upper bound), where the
    mass lies at the lower one; a campaign's draws now sit just above the lower bound."""
    from radopt.campaign.draws import sample
    from radopt.campaign.spec import Dispersion

    d = Dispersion(
        key="mismatch.force_gain", dist="truncnormal", mean=mean, sigma=sigma, low=low, high=high
    )
    x = sample(d, np.random.default_rng(0), size=2000)
    assert x.max() < high and np.median(x) < low + (high - low) / 100
    assert abs(x.mean() - _truncnormal_mean(mean, sigma, low, high)) < 5 * x.std() / np.sqrt(x.size)


# --- an interrupted solve's summary has the same keys whatever it was doing ----------------


@pytest.mark.parametrize(
    ("partial", "where"),
    [
        (None, "outside_ipopt"),  # during the build (a cold compile), before IPOPT reports
        ({"iterations": 3, "solve_time_s": 1.5}, "ipopt"),
        ({"diagnosis": ["interrupted while the binding limits were diagnosed"]}, "diagnosis"),
    ],
)
def test_an_interrupted_solve_summary_has_the_same_keys_at_every_stage(
    tmp_path, monkeypatch, partial, where
):
    """A Ctrl-C during the cold OCP compile wrote a summary.json without "iterations" (a test
    reading it died of KeyError); now the keys are the same whether the signal came in the
    build, in IPOPT or in the diagnosis, with null where nothing existed yet."""
    import json

    import radopt.ocp as ocp
    from radopt.cli import main

    def stopped(*a, **k):
        exc = KeyboardInterrupt()
        if partial is not None:
            exc.radopt_partial = partial
        raise exc

    monkeypatch.setattr(ocp, "solve_ocp", stopped)
    out = tmp_path / "o"
    assert main(["solve", "slew_90deg", "--out", str(out)]) == 130
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["stopped_in"] == where
    base = {"name", "status", "iterations", "solve_time_s", "diagnosis", "stopped_in"}
    assert base | {"limits", "provenance"} <= set(s)
    assert set(s) - base == {"limits", "provenance"}
    for key in ("iterations", "solve_time_s", "diagnosis"):
        assert s[key] == (partial or {}).get(key)
    assert not (out / ".radopt.lock").exists()


# --- hard limits hold for every controller at any configured limit -------------------------


def _small_limit_slew():
    return load_scenario(
        "slew_settle",
        estimator="truth",
        duration_s=500.0,
        overrides={"limits.dT_max_K": 0.02},
    )


@pytest.mark.parametrize("controller", ["pd", "torque"])
def test_the_torque_level_controllers_hold_a_small_dT_limit(controller):
    """With [limits] dT_max_K = 0.02 the PD's true |dT| reached 0.02367 K (18 % over) on
    slew_settle, status ok; the inner loop's dT guard now keeps every pair within it."""
    from radopt.mpc.runner import run_closed_loop

    s = run_closed_loop(_small_limit_slew(), controller, progress=False).summary
    assert s["status"] == "ok" and s["limits_violated"] is None
    assert s["max_abs_dT_K"] <= 0.02


def test_the_dT_guard_caps_each_current_by_the_room_left():
    """The cap by hand: (dT_max - e - sign(i) dT_meas) / (1.1 b h), with dT_max 2 K, e 0.01 K,
    h 1 s; a current that pulls dT back towards zero gets the larger room."""
    from radopt.mpc.inner_loop import GAIN_MARGIN, InnerLoop
    from radopt.spacecraft.loader import load_spacecraft

    sc = load_spacecraft()
    il = InnerLoop(sc, 1.0, dT_uncertainty_K=0.01)
    n = sc.n_pairs
    b = il.b
    i = np.where(np.arange(n) % 2 == 0, 0.1, -0.1)
    dT = np.full(n, 1.5)  # K, every pair
    cap = il.dT_cap_A(i, dT)
    # even pairs push dT up from 1.5 K: room 2 - 0.01 - 1.5 = 0.49 K; odd pull it down:
    # room 2 - 0.01 + 1.5 = 3.49 K
    room = np.where(i > 0, 0.49, 3.49)
    np.testing.assert_allclose(cap, room / (1.0 * GAIN_MARGIN * b), rtol=1e-12)
    # past the limit in the current's direction: no current that way at all
    assert np.all(il.dT_cap_A(np.full(n, 0.1), np.full(n, 2.5)) == 0.0)


def test_a_run_that_breaks_a_hard_limit_is_limits_violated_and_exits_1(
    monkeypatch, tmp_path, capfd
):
    """Without the guard (the old inner loop) the same run broke the limit and said "ok";
    the logged true state is now checked: status limits_violated, the worst excess named, exit
    1 with one line."""
    import json

    import radopt.mpc.inner_loop as inner
    import radopt.mpc.scenario as scen
    from radopt.cli import main

    monkeypatch.setattr(
        inner.InnerLoop, "dT_cap_A", lambda self, i, d: np.full(np.shape(i), np.inf)
    )
    monkeypatch.setattr(scen, "load_scenario", lambda *a, **k: _small_limit_slew())
    out = tmp_path / "o"
    code = main(["mpc", "slew_settle", "--controller", "pd", "--out", str(out)])
    err = [ln for ln in capfd.readouterr().err.splitlines() if ln.startswith("radopt:")]
    assert code == 1 and len(err) == 1
    assert "pd: the plant broke its hard limits: pair |dT| 0.0236" in err[0]
    s = json.loads((out / "summary.json").read_text())
    v = s["limits_violated"]["dT_K"]
    assert s["status"] == "limits_violated" and v["limit"] == 0.02
    assert v["worst"] == pytest.approx(0.02 * (1 + v["excess_rel"]), rel=1e-12)
    assert v["worst"] == pytest.approx(s["max_abs_dT_K"], rel=1e-12)


# --- a dispersion of a key the scenario does not use is an error ---------------------------


def _campaign_file(tmp_path, scenario, key, low, high, estimator=None):
    est = f'estimator = "{estimator}"\n' if estimator else ""
    f = tmp_path / "c.toml"
    f.write_text(
        f'[campaign]\nscenario = "{scenario}"\ncontroller = "pd"\nruns = 3\nseed = 1\n'
        f'duration_s = 5.0\n{est}\n[[dispersions]]\nkey = "{key}"\ndist = "uniform"\n'
        f"low = {low}\nhigh = {high}\n"
    )
    return f


def test_dispersing_the_altitude_with_gravity_gradient_off_is_refused(tmp_path):
    """disturbances.altitude_m dispersed on hold_srp (gravity gradient off) was accepted and
    every metric was bit-identical to the undispersed campaign."""
    f = _campaign_file(tmp_path, HOLD, "disturbances.altitude_m", 4e5, 6e5)
    with pytest.raises(
        InputError, match=r"altitude_m' does nothing here: .*gravity gradient is off"
    ):
        load_campaign(f)


def test_dispersing_the_sun_with_srp_off_is_refused_unless_a_star_tracker_sees_it(tmp_path):
    """disturbances.sun_I with SRP off did nothing on the truth sensing; with the MEKF the
    star tracker's Sun exclusion still reads it, so it stays dispersible there."""
    scen = tmp_path / "no_srp.toml"
    scen.write_text(HOLD.read_text().replace("srp = true", "srp = false", 1))
    f = _campaign_file(tmp_path, scen, "disturbances.sun_I", 0.5, 0.7, estimator="truth")
    with pytest.raises(InputError, match=r"sun_I' does nothing here: .*no star tracker excludes"):
        load_campaign(f)
    f = _campaign_file(tmp_path, scen, "disturbances.srp_pressure_N_per_m2", 4e-6, 5e-6)
    with pytest.raises(InputError, match=r"srp_pressure_N_per_m2' does nothing here"):
        load_campaign(f)
    text = scen.read_text()
    assert "[sensors.star_tracker]\n" in text
    seen = tmp_path / "no_srp_sun_excluded.toml"
    seen.write_text(
        text.replace(
            "[sensors.star_tracker]\n", "[sensors.star_tracker]\nsun_exclusion_deg = 30.0\n"
        )
    )
    assert load_scenario(seen).sensors.star_tracker.sun_exclusion_rad > 0
    f = _campaign_file(tmp_path, seen, "disturbances.sun_I", 0.5, 0.7)
    assert load_campaign(f).dispersions[0].key == "disturbances.sun_I"


# --- campaign errors that name the file, the key and the real reason ----------------------


def _small_campaign(tmp_path, runs=2, extra=""):
    f = tmp_path / "small.toml"
    f.write_text(
        f'[campaign]\nscenario = "{HOLD}"\ncontroller = "pd"\nruns = {runs}\nseed = 2\n'
        "duration_s = 5.0\n" + extra + '\n[[dispersions]]\nkey = "mismatch.force_gain"\n'
        'dist = "uniform"\nlow = 0.9\nhigh = 1.1\n'
    )
    return f


def test_a_campaign_duration_past_the_scenarios_names_the_file_and_key(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text(f'[campaign]\nscenario = "{HOLD}"\ncontroller = "pd"\nduration_s = 1e5\n')
    with pytest.raises(InputError) as err:
        load_campaign(f)
    assert str(err.value).startswith("long.toml: campaign.duration_s: 100000 s is longer than")
    with pytest.raises(InputError, match=r"^--duration: 5000 s is longer than"):
        load_campaign(f, duration_s=5000.0)


def test_a_campaign_on_a_shipped_ocp_says_it_is_an_ocp(tmp_path):
    """scenario = "slew_90deg" said the file was "not found ... or shipped"; it is shipped,
    as an OCP problem."""
    f = tmp_path / "ocp.toml"
    f.write_text('[campaign]\nscenario = "slew_90deg"\ncontroller = "pd"\n')
    with pytest.raises(
        InputError, match=r"ocp\.toml: campaign\.scenario: .*'slew_90deg' is a shipped ocp file"
    ):
        load_campaign(f)


@pytest.fixture(scope="module")
def small_done(tmp_path_factory):
    """A two-run campaign flown once: (campaign file, its folder)."""
    from radopt.campaign.runner import run_campaign

    tmp = tmp_path_factory.mktemp("small")
    f = _small_campaign(tmp)
    run_campaign(load_campaign(f), tmp / "out", workers=1, progress=False, plots=False)
    return f, tmp / "out"


def test_a_damaged_campaign_json_is_named_with_what_is_wrong(small_done, tmp_path):
    import shutil

    from radopt.campaign.runner import replay, run_campaign

    f, done = small_done
    out = tmp_path / "copy"
    shutil.copytree(done, out)
    (out / "campaign.json").write_text('{"fingerprint": "abc", "spec": {')
    want = r"campaign\.json: damaged, not JSON \(.* at line 1, column \d+\)"
    with pytest.raises(InputError, match=want):
        replay(out, 0)
    with pytest.raises(InputError, match=want):
        run_campaign(load_campaign(f), out, resume=True, progress=False, plots=False)


def test_a_replay_refused_for_an_edited_seed_blames_the_edit_not_the_scenario(small_done, tmp_path):
    import json
    import shutil

    from radopt.campaign.runner import replay
    from radopt.errors import RadoptError

    _, done = small_done
    out = tmp_path / "copy"
    shutil.copytree(done, out)
    data = json.loads((out / "campaign.json").read_text())
    data["spec"]["seed"] = 99
    (out / "campaign.json").write_text(json.dumps(data))
    with pytest.raises(RadoptError) as err:
        replay(out, 0)
    assert "campaign.json was edited since the campaign ran" in str(err.value)
    assert "scenario file" not in str(err.value)


def test_resume_into_a_folder_of_another_command_is_refused(tmp_path):
    """--resume into an `mpc` run's folder started a new campaign and overwrote its summary."""
    from radopt.campaign.runner import run_campaign

    out = tmp_path / "mpc_run"
    out.mkdir()
    (out / "summary.json").write_text('{"scenario": "hold_srp", "controller": "pd"}')
    spec = load_campaign(_small_campaign(tmp_path))
    for resume in (True, False):
        with pytest.raises(InputError, match="holds the outputs of another command"):
            run_campaign(spec, out, resume=resume, progress=False, plots=False)
    assert (out / "summary.json").read_text() == '{"scenario": "hold_srp", "controller": "pd"}'


def test_an_interrupted_resume_leaves_a_summary_that_matches_its_table(
    small_done, tmp_path, monkeypatch
):
    """A SIGTERM during `--resume --runs 20` left the old 10-run summary.json beside a 19-row
    table; the summary is now written from the table at the interruption."""
    import json
    import shutil

    import radopt.campaign.runner as R
    from radopt.campaign.table import read_rows

    f, done = small_done
    out = tmp_path / "copy"
    shutil.copytree(done, out)
    real = R._run_all

    def one_more_then_stop(spec, client, todo, rows, table, cols, logf, progress):
        real(spec, client, todo[:1], rows, table, cols, logf, progress)
        raise KeyboardInterrupt

    monkeypatch.setattr(R, "_run_all", one_more_then_stop)
    spec = load_campaign(f, runs=4)
    with pytest.raises(KeyboardInterrupt):
        R.run_campaign(spec, out, resume=True, workers=1, progress=False, plots=False)
    s = json.loads((out / "summary.json").read_text())
    rows = read_rows(out / "runs.parquet")
    assert len(rows) == 3 and s["runs"] == 3 and s["status"] == "interrupted"
    done_s = json.loads((done / "summary.json").read_text())
    assert done_s["status"] == "complete" and set(s) == set(done_s)


# --- the campaign's edges: schedulers, workers ---------------------------------------------


def test_a_scheduler_file_that_is_not_json_is_one_line(tmp_path):
    from radopt.campaign.runner import open_client

    f = tmp_path / "sched.txt"
    f.write_text("not json")
    with pytest.raises(
        InputError, match=r"^--scheduler: .*sched\.txt is not a Dask scheduler file"
    ):
        open_client(scheduler=str(f))
    f.write_text('{"id": "x"}')
    with pytest.raises(InputError, match=r'holds no scheduler "address"'):
        open_client(scheduler=str(f))
    with pytest.raises(InputError, match=r"expected a scheduler address \(tcp://host:port\)"):
        open_client(scheduler="nonsense")


@pytest.mark.parametrize("service", ["nothing", "silent"])
def test_a_scheduler_address_where_no_scheduler_answers_is_one_line(monkeypatch, service):
    """Nothing listening, or another service on the port (it accepts, never speaks Dask):
    40-line tracebacks, once numpy failing to allocate 3 EiB; now one line within the
    deadline (shortened to 1 s here)."""
    import socket
    import threading

    import radopt.campaign.runner as R

    monkeypatch.setattr(R, "SCHEDULER_TIMEOUT_S", 1)
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    port = srv.getsockname()[1]
    if service == "nothing":
        srv.close()
    else:
        srv.listen()
        held = []
        threading.Thread(target=lambda: held.append(srv.accept()), daemon=True).start()
    try:
        with pytest.raises(
            InputError,
            match=rf"^--scheduler: no Dask scheduler answered at tcp://127\.0\.0\.1:{port} "
            r"within 1 s",
        ):
            R.open_client(scheduler=f"tcp://127.0.0.1:{port}")
    finally:
        srv.close()


def test_workers_are_capped_by_what_the_machine_holds(monkeypatch, caplog):
    """--workers 512 on 2 cores was accepted: no result in 300 s, then spawn tracebacks. The
    local cluster is capped at 4 workers a core and by the memory available, with the reason."""
    import os

    import dask.distributed

    import radopt.campaign.runner as R

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(R, "_memory_available_B", lambda: 3 * 2**30)
    assert R.workers_cap() == (6, "3.0 GiB available at 512 MiB a worker")
    monkeypatch.setattr(R, "_memory_available_B", lambda: 64 * 2**30)
    assert R.workers_cap() == (8, "2 core(s), at most 4 single-threaded workers a core")
    # the memory a process can take is MemAvailable (free plus page cache), when there is one
    if Path("/proc/meminfo").is_file():
        text = Path("/proc/meminfo").read_text()
        want = next(
            int(ln.split()[1]) * 1024 for ln in text.splitlines() if ln.startswith("MemAvailable:")
        )
        monkeypatch.undo()
        assert abs(R._memory_available_B() - want) < 2**28  # within 256 MiB of a moment ago
        monkeypatch.setattr(os, "cpu_count", lambda: 2)
        monkeypatch.setattr(R, "_memory_available_B", lambda: 64 * 2**30)
    seen = {}

    class FakeCluster:
        def __init__(self, n_workers, **kw):
            seen["n"] = n_workers

    monkeypatch.setattr(dask.distributed, "LocalCluster", FakeCluster)
    monkeypatch.setattr(dask.distributed, "Client", lambda cluster: "client")
    with caplog.at_level("WARNING", logger="radopt"):
        R.open_client(workers=512)
    assert seen["n"] == 8
    assert "--workers 512: capped at 8 (2 core(s), at most 4" in caplog.text
    R.open_client(workers=3)
    assert seen["n"] == 3


# --- a run's log records how it ended ------------------------------------------------------


def test_summarize_reports_a_plant_failure_from_the_log_alone(tmp_path):
    """`radopt summarize` on the log of a plant_failed run reported pointing and said nothing
    of the failure (the log held no failure record); the log's end record says it now."""
    from radopt.mpc.run_log import summarize_log
    from radopt.mpc.runner import run_closed_loop
    from radopt.scenario import Disturbances

    d = Disturbances()
    object.__setattr__(d, "torque_const_Nm", np.array([1e300, 0.0, 0.0]))  # past the checks
    sc = dataclasses.replace(load_scenario(HOLD, duration_s=3.0), disturbances=d)
    run = run_closed_loop(sc, "pd", tmp_path / "o", progress=False)
    assert run.summary["status"] == "plant_failed"
    s = summarize_log(tmp_path / "o" / "log.jsonl")
    assert s["status"] == "plant_failed" and "plant integration failed" in s["error"]
    assert s["pointing_rms_arcsec"] is None and s["steps"] == 0
    run_closed_loop(load_scenario(HOLD, duration_s=3.0), "pd", tmp_path / "k", progress=False)
    s = summarize_log(tmp_path / "k" / "log.jsonl")
    assert s["status"] == "completed" and s["error"] is None and s["steps"] == 3
    assert s["pointing_rms_arcsec"] is not None  # scored from the step rows (t > 0)
    # a log cut before its end record (a process killed) says so
    lines = (tmp_path / "k" / "log.jsonl").read_text().splitlines()
    cut = tmp_path / "cut.jsonl"
    cut.write_text("\n".join(lines[:-1]) + "\n")
    assert summarize_log(cut)["status"] == "incomplete"


# --- a crash of any kind never leaves a lock that blocks the next run ----------------------


@pytest.mark.parametrize("signame", ["SIGKILL", "SIGBUS"])
def test_a_run_killed_by_a_signal_leaves_a_lock_the_next_run_takes_over(tmp_path, signame):
    """A SIGBUS (the damaged library's crash) or SIGKILL leaves .radopt.lock behind (no code
    runs at such a death); the next run into the folder finds its pid gone and takes it over."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from radopt.cli import main

    out = tmp_path / "o"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "radopt.cli",
            "mpc",
            str(HOLD),
            "--controller",
            "pd",
            "--out",
            str(out),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    log = out / "log.jsonl"
    try:
        while proc.poll() is None:  # the event: the run is flying (rows logged)
            if log.exists() and log.read_text().count("\n") >= 3:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before the signal"
        os.kill(proc.pid, getattr(signal, signame))
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -getattr(signal, signame)
    lock = out / ".radopt.lock"
    assert lock.read_text().strip() == str(proc.pid)  # left behind by the dead run
    assert main(["mpc", str(HOLD), "--controller", "pd", "--duration", "2", "--out", str(out)]) == 0
    assert not lock.exists()


def test_the_cli_says_when_it_caps_the_workers(monkeypatch, capsys, tmp_path):
    import radopt.cli.campaign as C
    from radopt.cli import main

    seen = {}

    def fake_run(spec, out, **kw):
        seen.update(kw)
        raise KeyboardInterrupt  # stop before any cluster starts

    monkeypatch.setattr(C, "workers_cap", lambda: (8, "2 core(s), at most 4 a core"))
    monkeypatch.setattr(C, "run_campaign", fake_run)
    f = _small_campaign(tmp_path)
    main(["campaign", str(f), "--out", str(tmp_path / "o"), "--workers", "16"])
    err = capsys.readouterr().err
    assert "radopt: note: --workers 16: capped at 8 (2 core(s), at most 4 a core)" in err
    assert seen["workers"] == 16  # the library caps it again (and logs why)


def test_a_campaign_where_no_run_completed_exits_1(monkeypatch, capsys, tmp_path):
    """Every worker died (a damaged library), every run was recorded as KilledWorker, and the
    campaign exited 0; a campaign with no completed run is now a failure (exit 1, one line)."""
    import types

    import radopt.cli.campaign as C
    from radopt.cli import main

    report = {"runs": 2, "completed": 0, "failed": 2, "results": "t", "metrics": {}}

    def fake_run(spec, out, **kw):
        return types.SimpleNamespace(report=report, out_dir=out, rows={})

    monkeypatch.setattr(C, "run_campaign", fake_run)
    monkeypatch.setattr(C, "print_campaign", lambda rep: None)
    f = _small_campaign(tmp_path)
    assert main(["campaign", str(f), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no run of the campaign completed (2 of 2 failed" in err[0]
    report.update(completed=1, failed=1)
    assert main(["campaign", str(f), "--out", str(tmp_path / "o")]) == 0


# --- the review of the inner loop's guard ---------------------------------------------------


def test_a_capped_pair_unwinds_its_integrator():
    """The anti-windup froze the integrator of any capped pair, also when the error would
    unwind it: wound up at the current limit, a pair stayed at 1.929 K when asked for 1.5 K
    (a first-order pair, dT' = b i - dT / 30 s). It integrates unwinding errors now."""
    from radopt.mpc.inner_loop import InnerLoop
    from radopt.spacecraft.loader import load_spacecraft

    sc = load_spacecraft()
    il = InnerLoop(sc, 1.0)
    dT = np.zeros(sc.n_pairs)
    for k in range(660):
        cmd = np.full(sc.n_pairs, 2.0 if k < 60 else 1.5)
        i = il.command(cmd, dT)
        dT = dT + (il.b * i - dT / 30.0) * 1.0  # Euler, 1 s: the toy pair
        assert np.all(np.abs(dT) <= 2.0 + 1e-12)
    np.testing.assert_allclose(dT, 1.5, atol=0.02)


def test_the_guard_allows_for_the_command_latency_and_refuses_an_allowance_past_the_limit():
    """With a command latency the previous command still acts after the sample: the guard
    counts it as measurement age. An allowance at or past dT_max (every cap 0: the PD and the
    torque MPC commanding nothing for the whole run) is an error naming the keys."""
    from radopt.mpc.runner import measurement_uncertainty

    sc = load_scenario(HOLD, duration_s=5.0, estimator="truth")
    late = dataclasses.replace(sc, command_latency_s=0.5)
    assert measurement_uncertainty(late)["measurement_age_s"] == 0.5
    slow = dataclasses.replace(sc, delay_steps=4)  # 4 s old at up to 0.557 K/s: 2.23 K
    from radopt.mpc.runner import make_controller

    with pytest.raises(InputError, match=r"dT guard: .* is at least limits\.dT_max_K = 2 K"):
        make_controller(slow, "pd")
    assert make_controller(dataclasses.replace(sc, delay_steps=3), "pd") is not None


def test_a_run_that_stops_on_an_error_of_the_code_is_not_logged_as_completed(monkeypatch, tmp_path):
    import json

    import radopt.mpc.runner as R

    real, calls = R.apply_command, []

    def fails_at_step_3(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("a bug")
        return real(*a, **k)

    monkeypatch.setattr(R, "apply_command", fails_at_step_3)
    with pytest.raises(RuntimeError, match="a bug"):
        R.run_closed_loop(load_scenario(HOLD, duration_s=5.0), "pd", tmp_path / "o", progress=False)
    end = json.loads((tmp_path / "o" / "log.jsonl").read_text().splitlines()[-1])
    assert end["end"] and end["status"] == "error" and end["steps"] == 2


def test_an_own_ted_module_of_a_shipped_name_is_tried_once(tmp_path):
    from radopt.design.problem import load_design

    text = resolve_problem("design_3u").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("ted = ")]  # the default list
    own = (
        '\n[[teds]]\nname = "TEC-7-1.0"\nseebeck_V_per_K = 3e-3\nresistance_ohm = 0.2\n'
        "conductance_W_per_K = 0.01\ncurrent_max_A = 2.0\nvoltage_max_V = 1.0\n"
        "mass_kg = 5e-4\nside_m = 5e-3\n"
    )
    f = tmp_path / "d.toml"
    f.write_text(
        "\n".join(lines).replace(
            'spacecraft = "spacecraft/',
            f'spacecraft = "{resolve_problem("design_3u").parent}/spacecraft/',
        )
        + own
    )
    names = [t.name for t in load_design(f).teds]
    assert sorted(names) == sorted(set(names)) and "TEC-7-1.0" in names
    assert next(t for t in load_design(f).teds if t.name == "TEC-7-1.0").seebeck_V_per_K == 3e-3


# --- design, simulate and bench stopped at each stage ---------------------------------------

_SMALL_DESIGN = """[design]
spacecraft = "spacecraft/cubesat_3u.toml"
torque_required_Nm = 2.1e-8
power_max_W = 0.05
dT_max_K = 2.0
sink_temperature_K = [263.0, 313.0]
mission_years = 3.0
leak_rate_Pa_m3_per_s = 1.0e-12
faces = ["+x", "-x", "+y", "-y"]

[space]
gases = ["Ar"]
pressure_Pa = [0.1, 100.0]
gap_m = [2.0e-4, 5.0e-3]
vane_length_m = [0.02, 0.15]
vane_width_m = [0.01, 0.04]
pairs_per_face = [2, 3]
ted = ["TEC-17-0.6"]

[objective]
minimise = ["power_W", "actuator_mass_kg"]
starts = 2
front_points = 2
"""


def _stop_on_call(n: int, real=None):
    """A stand-in that raises KeyboardInterrupt on its n-th call (1-based); the calls before
    it go to `real` (None: return None)."""
    calls = []

    def f(*a, **k):
        calls.append(1)
        if len(calls) >= n:
            raise KeyboardInterrupt
        return None if real is None else real(*a, **k)

    return f


@pytest.mark.parametrize("stage", ["build", "search", "diagnosis", "writing"])
def test_an_interrupted_design_leaves_the_same_keys_at_every_stage(tmp_path, monkeypatch, stage):
    """A Ctrl-C in `radopt design` left no record at all (the traceback's stage decided what
    a reader could find); now design.json holds the same keys whichever stage it came in."""
    import json

    import radopt.cli.design as cli_design
    import radopt.design.solve as ds
    from radopt.cli import main
    from radopt.design.solve import INTERRUPTED_KEYS

    f = tmp_path / "d.toml"
    f.write_text(_SMALL_DESIGN)
    if stage == "build":
        monkeypatch.setattr(ds._GasSolver, "__init__", _stop_on_call(1))
    elif stage == "search":  # the third IPOPT solve: two done, the first candidate under way
        monkeypatch.setattr(ds._GasSolver, "solve", _stop_on_call(3, ds._GasSolver.solve))
    elif stage == "diagnosis":  # no solve succeeds: the elastic diagnosis runs, and is stopped
        monkeypatch.setattr(ds._GasSolver, "solve", lambda self, *a, **k: None)
        monkeypatch.setattr(ds._GasSolver, "binding_group", _stop_on_call(1))
    else:
        monkeypatch.setattr(cli_design, "write_outputs", _stop_on_call(1))
    out = tmp_path / "o"
    assert main(["design", str(f), "--out", str(out), "--json"]) == 130
    d = json.loads((out / "design.json").read_text())
    assert set(d) == {"name", "status", *INTERRUPTED_KEYS}
    assert d["status"] == "interrupted" and d["stopped_in"] == stage and d["name"] == "d"
    if stage == "build":
        assert all(d[k] is None for k in INTERRUPTED_KEYS if k != "stopped_in")
    elif stage == "search":
        assert d["n_solves"] == 0 and d["candidates_done"] == 0 and d["candidates"] >= 1
    else:
        assert d["candidates_done"] == d["candidates"] >= 1
    assert not (out / ".radopt.lock").exists()


@pytest.mark.parametrize("stage", ["build", "simulate", "writing"])
def test_an_interrupted_simulation_leaves_the_same_keys_at_every_stage(
    tmp_path, monkeypatch, stage
):
    """A Ctrl-C in `radopt simulate` left log.csv and no summary; now summary.json has the
    same keys at every stage, with the intervals done (those log.csv holds) once there."""
    import json

    import radopt.dynamics.open_loop as ol
    from radopt.cli import main
    from radopt.dynamics.plant import Plant, Trajectory

    if stage == "build":
        monkeypatch.setattr(ol, "Plant", _stop_on_call(1))
    elif stage == "simulate":  # the third interval: two done and logged
        monkeypatch.setattr(Plant, "step", _stop_on_call(3, Plant.step))
    else:
        monkeypatch.setattr(Trajectory, "save_npz", _stop_on_call(1))
    out = tmp_path / "o"
    assert main(["simulate", "open_loop_step", "--out", str(out), "--json"]) == 130
    s = json.loads((out / "summary.json").read_text())
    assert set(s) == {"name", "status", *ol.INTERRUPTED_KEYS}
    assert s["status"] == "interrupted" and s["stopped_in"] == stage
    if stage == "build":
        assert s["steps"] is None and s["duration_s"] is None
    elif stage == "simulate":
        rows = (out / "log.csv").read_text().splitlines()[1:]
        assert s["steps"] == 2 == len(rows)
        assert s["duration_s"] == pytest.approx(2 * float(rows[0].split(",")[0]))
    else:
        assert s["steps"] is None  # the run was over; the file being written did not exist
    assert not (out / ".radopt.lock").exists()
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize("stage", ["build", "work", "writing"])
def test_an_interrupted_bench_prints_no_half_json_and_stops_its_busy_processes(
    tmp_path, monkeypatch, capsys, stage
):
    """`radopt bench mpc` writes its result only as JSON on stdout: stopped at any stage it
    prints nothing there, exits 130, and leaves none of its CPU-bound processes running."""
    import radopt.cli.closed_loop as cl
    import radopt.mpc.bench as bench
    from radopt.cli import main

    spun: list = []
    real_spin = bench._spin_processes
    monkeypatch.setattr(bench, "_spin_processes", lambda n: spun.extend(real_spin(n)) or spun)
    args = ["bench", "mpc", "--steps", "2", "--json"]
    if stage == "build":
        monkeypatch.setattr(bench, "run_closed_loop", _stop_on_call(1))
    elif stage == "work":  # while the busy processes run
        monkeypatch.setattr(bench, "machine_load", lambda: {"load_1min": 0.0, "cpus": 2})

        def run(*a, **k):
            if spun:
                raise KeyboardInterrupt
            return types.SimpleNamespace(solve_ms=np.ones(3), summary={"fallbacks": 0})

        monkeypatch.setattr(bench, "run_closed_loop", run)
        args += ["--busy", "2"]
    else:
        monkeypatch.setattr(cl, "bench_mpc", lambda *a, **k: {"horizon_sweep": {}})
        monkeypatch.setattr(cl, "plot_horizon_sweep", _stop_on_call(1))
        args += ["--horizons", "2", "--plot", str(tmp_path / "h.png")]
    assert main(args) == 130
    assert capsys.readouterr().out == ""
    if stage == "work":
        assert len(spun) == 2 and all(p.poll() is not None for p in spun)


def test_a_campaign_on_many_workers_shuts_down_quietly(tmp_path):
    """`--workers 16` finished but printed a 30-line Dask heartbeat traceback as the cluster
    closed. Eight workers (the cap on two cores: 4 a core) fly eight short runs; stderr has
    the progress and radopt's own lines, no traceback and no Dask log record. ~30 s: eight
    worker processes start on two cores, each importing radopt and building its controller
    (the cap itself is what the test needs, so it is not cut)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    f = tmp_path / "c.toml"
    f.write_text(
        '[campaign]\nscenario = "hold_srp"\ncontroller = "pd"\nruns = 8\nseed = 3\n'
        'duration_s = 3.0\n\n[[dispersions]]\nkey = "mismatch.force_gain"\n'
        'dist = "uniform"\nlow = 0.95\nhigh = 1.05\n'
    )
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = tmp_path / "o"
    p = subprocess.run(
        [sys.executable, "-m", "radopt.cli", "campaign", str(f), "--out", str(out)]
        + ["--workers", "8", "--json"],
        env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    assert json.loads(p.stdout)["runs"] == 8
    err = p.stderr
    for needle in ("Traceback", "distributed.", "CommClosedError", "heartbeat"):
        assert needle not in err, err[-3000:]
