"""Monte Carlo campaigns (radopt.campaign): draws, what the plant ran with, reproducibility.

Truths used: the distributions' moments in closed form; the plant's parameters read inside a
run (not from the draws); the same table from one worker, two workers, an external
scheduler, a killed-and-resumed campaign and an in-process loop in reverse order.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from radopt.campaign import load_campaign, replay, run_campaign
from radopt.campaign import worker as W
from radopt.campaign.apply import scenario_for_run
from radopt.campaign.draws import draw_run, run_seed
from radopt.campaign.metrics import TIMING, requirement_value, statistics
from radopt.campaign.runner import campaign_report
from radopt.campaign.table import read_rows
from radopt.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
RADOPT = [PY, "-m", "radopt.cli"]

BASE = """
[campaign]
scenario = "hold_srp"
controller = "{controller}"
runs = {runs}
seed = 11
duration_s = {duration}
keep_worst = 1
"""
DISP = """
[[dispersions]]
key = "mismatch.force_gain"
dist = "normal"
mean = 1.0
sigma = 0.05

[[dispersions]]
key = "mismatch.inertia_scale"
dist = "uniform"
low = 0.9
high = 1.1

[[dispersions]]
key = "sensors.star_tracker.sigma_cross_arcsec"
dist = "uniform"
low = 3.0
high = 9.0

[[dispersions]]
key = "initial.attitude_error_deg"
dist = "uniform"
low = 0.001
high = 0.003

[[dispersions]]
key = "failures"
dist = "choice"
values = [[], [{ pair = 5, t_s = 4.0 }]]

[[requirements]]
metric = "pointing_rms_arcsec"
max = 500.0
quantile = 0.9
"""


def write_campaign(tmp: Path, text: str, name: str = "c.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def spec_of(tmp: Path, controller="pd", runs=6, duration=12.0, extra=DISP):
    text = BASE.format(controller=controller, runs=runs, duration=duration) + extra
    return load_campaign(write_campaign(tmp, text))


def comparable(rows: dict) -> dict:
    """The rows without the timing/placement columns (those differ between identical runs)."""
    return {i: {k: v for k, v in r.items() if k not in TIMING} for i, r in rows.items()}


# --- the campaign file ---------------------------------------------------------------------


def test_shipped_campaign_reads():
    spec = load_campaign("campaign_hold.toml")
    assert spec.runs == 200 and spec.controller == "full" and spec.duration_s == 600.0
    keys = [d.key for d in spec.dispersions]
    assert "mismatch.force_gain" in keys and "failures" in keys
    assert [r.metric for r in spec.requirements][0] == "pointing_rms_arcsec"


@pytest.mark.parametrize(
    "disp, needle",
    [
        ('key = "mismatch.force_gian"\ndist = "normal"\nmean = 1.0\nsigma = 0.1', "force_gian"),
        ('key = "spacecraft.inertia_kgm2"\ndist = "normal"\nmean = 1\nsigma = 0.1', "spacecraft"),
        ('key = "limits.dT_max_K"\ndist = "uniform"\nlow = 1\nhigh = 2', "design under test"),
        # the campaign flies pd: the NMPC's weights would do nothing
        ('key = "nmpc.w_current"\ndist = "uniform"\nlow = 1\nhigh = 2', "reads no [nmpc]"),
        ('key = "initial.q"\ndist = "uniform"\nlow = 0\nhigh = 1', "initial.attitude_error_deg"),
        ('key = "mismatch.force_gain"\ndist = "gamma"\nmean = 1\nsigma = 1', "gamma"),
        ('key = "mismatch.force_gain"\ndist = "uniform"\nlow = 2\nhigh = 1', "high"),
        ('key = "mismatch.force_gain"\ndist = "normal"\nmean = 1', "sigma"),
        ('key = "mismatch.force_gain"\ndist = "normal"\nmean = 1\nsigma = 1\nlow = 0', "low"),
        ('key = "failures"\ndist = "uniform"\nlow = 0\nhigh = 1', "choice"),
        # the scenario flies the estimator: truth-sensing noise would do nothing
        ('key = "sensors.attitude_noise_arcsec"\ndist = "uniform"\nlow = 0\nhigh = 1', "truth"),
    ],
)
def test_bad_dispersions_are_named(tmp_path, disp, needle):
    text = BASE.format(controller="pd", runs=3, duration=5.0) + "[[dispersions]]\n" + disp
    with pytest.raises(InputError) as e:
        load_campaign(write_campaign(tmp_path, text))
    assert needle in str(e.value) and "c.toml" in str(e.value)


def test_unknown_campaign_key_and_metric(tmp_path):
    text = BASE.format(controller="pd", runs=3, duration=5.0) + "wrkers = 3\n"
    with pytest.raises(InputError, match="wrkers"):
        load_campaign(write_campaign(tmp_path, text))
    text = BASE.format(controller="pd", runs=3, duration=5.0)
    text += '[[requirements]]\nmetric = "pointing_rmss"\nmax = 1.0\n'
    with pytest.raises(InputError, match="pointing_rmss"):
        load_campaign(write_campaign(tmp_path, text))


def test_duration_longer_than_the_scenario_is_refused(tmp_path):
    with pytest.raises(InputError, match="duration"):
        spec_of(tmp_path, duration=5000.0)


def test_invalid_dispersion_is_an_error_before_any_run(tmp_path):
    """A normal draw of the inertia scale below the loader's 0.1 (a negative inertia) in some
    run stops the campaign before it starts, naming the key and the run."""
    from radopt.campaign.apply import validate_draws

    extra = '[[dispersions]]\nkey = "mismatch.inertia_scale"\ndist = "normal"\n'
    extra += "mean = 1.0\nsigma = 0.6\n"
    spec = spec_of(tmp_path, runs=40, extra=extra)
    with pytest.raises(InputError) as e:
        validate_draws(spec, range(spec.runs))
    msg = str(e.value)
    assert "inertia_scale" in msg and "run " in msg
    out = tmp_path / "out"
    with pytest.raises(InputError):
        run_campaign(spec, out, workers=1, progress=False)
    assert not (out / "runs.parquet").exists()  # nothing ran


# --- the draws -------------------------------------------------------------------------------


def _moments_spec(tmp_path):
    extra = """
[[dispersions]]
key = "mismatch.force_gain"
dist = "normal"
mean = 1.2
sigma = 0.1
[[dispersions]]
key = "mismatch.alpha_scale"
dist = "uniform"
low = 0.8
high = 1.1
[[dispersions]]
key = "mismatch.gap_conductance_scale"
dist = "truncnormal"
mean = 1.0
sigma = 0.2
low = 0.9
high = 1.5
[[dispersions]]
key = "mismatch.ted_conductance_scale"
dist = "lognormal"
mean = 1.5
sigma = 0.3
[[dispersions]]
key = "mismatch.inertia_scale"
dist = "uniform"
low = 0.9
high = 1.1
per_component = false
[[dispersions]]
key = "failures"
dist = "choice"
values = [[], [{ pair = 1, t_s = 1.0 }]]
weights = [3.0, 1.0]
"""
    return spec_of(tmp_path, runs=4000, extra=extra)


def test_draw_statistics_match_their_distributions(tmp_path):
    """n = 4000 runs through draw_run (the path the runs take). Means within 4 standard
    errors; standard deviations within 4 of their own standard errors (sigma sqrt(2/n) for a
    normal; the other laws' kurtosis allowed for by a wider 8 %)."""
    from scipy.special import ndtr

    spec = _moments_spec(tmp_path)
    n = spec.runs
    D = [draw_run(spec, i) for i in range(n)]

    def col(k):
        return np.array([d[k] for d in D], dtype=object)

    g = np.array(col("mismatch.force_gain"), float)
    assert abs(g.mean() - 1.2) < 4 * 0.1 / math.sqrt(n)
    assert abs(g.std(ddof=1) / 0.1 - 1) < 4 * math.sqrt(2 / n)
    u = np.array(col("mismatch.alpha_scale"), float)
    assert u.min() >= 0.8 and u.max() < 1.1
    # U[a, b]: mean (a + b)/2 = 0.95, sd (b - a)/sqrt(12) = 0.0866
    assert abs(u.mean() - 0.95) < 4 * 0.0866 / math.sqrt(n)
    assert abs(u.std(ddof=1) / 0.0866 - 1) < 0.08
    t = np.array(col("mismatch.gap_conductance_scale"), float)
    assert t.min() >= 0.9 and t.max() <= 1.5
    # truncated normal mean: mu + s (phi(a) - phi(b)) / (Phi(b) - Phi(a)), a = -0.5, b = 2.5
    a, b = (0.9 - 1.0) / 0.2, (1.5 - 1.0) / 0.2
    phi = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi)  # noqa: E731
    m_t = 1.0 + 0.2 * (phi(a) - phi(b)) / (ndtr(b) - ndtr(a))
    assert abs(t.mean() - m_t) < 4 * 0.2 / math.sqrt(n)
    ln = np.array(col("mismatch.ted_conductance_scale"), float)
    assert ln.min() > 0
    assert abs(ln.mean() - 1.5) < 4 * 0.3 / math.sqrt(n)
    assert abs(ln.std(ddof=1) / 0.3 - 1) < 0.08
    inert = np.array([d["mismatch.inertia_scale"] for d in D])
    assert inert.shape == (n, 3) and np.all(inert[:, 0] == inert[:, 2])  # one draw for all
    f = np.array([len(d["failures"]) for d in D])
    # weights 3:1 -> p(failure) = 0.25, binomial sd sqrt(p(1-p)/n)
    assert abs(f.mean() - 0.25) < 4 * math.sqrt(0.25 * 0.75 / n)


def test_draws_do_not_depend_on_runs_or_later_dispersions(tmp_path):
    a = spec_of(tmp_path, runs=10)
    b = a.with_runs(1000)
    assert draw_run(a, 7) == draw_run(b, 7) and run_seed(a, 7) == run_seed(b, 7)
    extra = DISP + '[[dispersions]]\nkey = "mismatch.alpha_scale"\ndist = "uniform"\n'
    extra += "low = 0.9\nhigh = 1.0\n"
    c = spec_of(tmp_path, runs=10, extra=extra)
    dc = draw_run(c, 7)
    dc.pop("mismatch.alpha_scale")
    assert dc == draw_run(a, 7)
    assert draw_run(a, 7) != draw_run(a, 8) and run_seed(a, 7) != run_seed(a, 8)


# --- what the plant ran with -------------------------------------------------------------------


def test_table_values_are_the_ones_the_plant_ran_with(tmp_path, monkeypatch):
    """Read the plant's parameters, initial state, failures and sensor settings inside the
    run (where the runner hands them to the plant and the sensors) and compare with the row."""
    import radopt.estimation.sensors as sensors_mod
    import radopt.mpc.runner as runner_mod
    from radopt.dynamics.quaternion import attitude_error_angle_rad

    spec = spec_of(tmp_path, runs=4)
    seen: dict = {"params": [], "x0": None, "failed": []}
    real_apply = runner_mod.apply_command

    def spy_apply(plant, x, u_sent, u_new, latency_s, params):
        if seen["x0"] is None:
            seen["x0"] = np.array(x)
        seen["params"].append(params)
        return real_apply(plant, x, u_sent, u_new, latency_s, params)

    real_suite = sensors_mod.SensorSuite.__init__

    def spy_suite(self, cfg, *a, **k):
        seen["sensors"] = cfg
        real_suite(self, cfg, *a, **k)

    real_set_failed = W.controllers_for

    monkeypatch.setattr(runner_mod, "apply_command", spy_apply)
    monkeypatch.setattr(sensors_mod.SensorSuite, "__init__", spy_suite)
    for rid in range(spec.runs):
        seen.update(params=[], x0=None)
        row = W.run_row(spec, rid)
        assert row["status"] in ("ok", "degraded"), row["error"]
        p = seen["params"][0]
        assert row["mismatch.force_gain"] == p.force_gain
        base = scenario_for_run(spec, rid).controller_params  # the nominal inertia
        for i in range(3):
            got = p.inertia_kgm2[i, i] / base.inertia_kgm2[i, i]
            assert row[f"mismatch.inertia_scale[{i}]"] == pytest.approx(got, rel=1e-14)
        arcsec = math.pi / 648000
        assert row["sensors.star_tracker.sigma_cross_arcsec"] == pytest.approx(
            seen["sensors"].star_tracker.sigma_cross_rad / arcsec, rel=1e-14
        )
        q0 = seen["x0"][:4]
        ang = float(np.degrees(attitude_error_angle_rad(q0, np.array([1.0, 0, 0, 0]))))
        assert row["initial.attitude_error_deg"] == pytest.approx(ang, rel=1e-9)
        assert 0.001 - 1e-9 <= ang <= 0.003 + 1e-9
        # the failure, when drawn, reaches the runner's schedule: pair 5 from t = 4 s
        fails = json.loads(row["failures"])
        assert row["failures.count"] == len(fails)
        assert fails in ([], [{"pair": 5, "t_s": 4.0}])
        # the drawn values are the applied ones here (none is normalised or clipped)
        d = draw_run(spec, rid)
        assert row["mismatch.force_gain"] == d["mismatch.force_gain"]
        assert fails == d["failures"]
    del real_set_failed


def test_failure_dispersion_reaches_the_plant(tmp_path):
    """A run that draws the pair-5 failure flies a plant whose pair-5 TED is open from 4 s (a
    ted_open fault: the flight software has to find it, tests/test_fdir.py), and a run that
    does not, none."""
    spec = spec_of(tmp_path, runs=12)
    ids = [i for i in range(spec.runs) if draw_run(spec, i)["failures"]]
    assert ids, "no run drew the failure"
    _, run, _ = W.fly(spec, ids[0])
    rows = run.summary["fdir"]["faults"]
    assert [(r["kind"], r["pair"], r["t_s"]) for r in rows] == [("ted_open", 5, 4.0)]
    other = next(i for i in range(spec.runs) if not draw_run(spec, i)["failures"])
    assert W.fly(spec, other)[1].summary["fdir"]["faults"] == []


# --- reuse of the controllers: a run does not depend on what the worker flew before -----------


@pytest.mark.parametrize("controller", ["pd", "torque", "full"])
def test_reused_controllers_give_the_fresh_result(tmp_path, controller):
    """A worker's controllers, reused and restored for another run, fly it as a fresh build
    does. ~25 s for "full" on a cold cache: its first build compiles the NMPC stage."""
    spec = spec_of(tmp_path, controller=controller, runs=3, duration=8.0)
    W._local.entry = None
    fresh = W.run_row(spec, 2)  # built for this run
    W.run_row(spec, 1)  # another run changes the controllers' state
    again = W.run_row(spec, 2)  # reused and restored
    assert again["setup_s"] == 0.0 < fresh["setup_s"]
    assert comparable({0: again}) == comparable({0: fresh})
    assert fresh["status"] in ("ok", "degraded")


def test_pristine_restores_arrays_in_place():
    class Thing:
        def __init__(self):
            self.buf = np.zeros(3)
            self.bufs = [np.zeros(2)]
            self.k = 0
            self.f = lambda: None

    t = Thing()
    ids = (id(t.buf), id(t.bufs[0]))
    p = W.Pristine(t)
    t.buf[:] = 5
    t.bufs[0][:] = 7
    t.k = 3
    t.extra = 1
    p.restore()
    assert np.all(t.buf == 0) and np.all(t.bufs[0] == 0) and t.k == 0
    assert (id(t.buf), id(t.bufs[0])) == ids  # same objects: bound buffers stay bound
    assert not hasattr(t, "extra")


# --- the campaign on Dask --------------------------------------------------------------------


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """One campaign straight through on a 2-worker LocalCluster: (spec, folder, result)."""
    tmp = tmp_path_factory.mktemp("campaign")
    spec = spec_of(tmp, runs=6)
    res = run_campaign(spec, tmp / "two", workers=2, progress=False)
    return spec, tmp, res


def test_campaign_report_and_table(straight):
    spec, tmp, res = straight
    rep = res.report
    assert set(rep) >= {
        "runs", "completed", "failed", "results", "metrics", "requirements", "wall_s",
        "runs_per_s",
    }  # fmt: skip
    assert rep["runs"] == 6 and rep["completed"] + rep["failed"] == 6
    st = rep["metrics"]["pointing_rms_arcsec"]
    assert set(st) == {"mean", "std", "p50", "p95", "p99", "p997", "max"}
    rows = read_rows(rep["results"])
    v = [rows[i]["pointing_rms_arcsec"] for i in range(6)]
    assert st["max"] == max(v) and st["mean"] == pytest.approx(np.mean(v), rel=1e-12)
    r = rep["requirements"][0]
    assert r["value"] == sorted(v)[math.ceil(0.9 * 5)]  # "higher" order statistic
    assert r["passed"] == (r["value"] <= 500.0)
    assert sorted(rows) == list(range(6)) and all(
        rows[i]["seed"] == run_seed(spec, i) for i in rows
    )
    figs = {Path(f).name for f in rep["figures"]}
    assert {"cdf_pointing_rms_arcsec.png", "sensitivity.png", "sensitivity.json"} <= figs
    sens = json.loads((tmp / "two" / "figures" / "sensitivity.json").read_text())
    assert set(sens["pointing_rms_arcsec"]) >= {"mismatch.force_gain"}
    assert rep["replay_mismatch"] == [] and len(rep["worst_runs"]) == 1
    worst = tmp / "two" / "worst" / f"run_{rep['worst_runs'][0]:05d}"
    assert (worst / "log.jsonl").is_file() and (worst / "closed_loop.png").is_file()


def test_one_worker_and_in_process_reverse_order_give_the_same_table(straight):
    spec, tmp, res = straight
    one = run_campaign(spec, tmp / "one", workers=1, progress=False, plots=False)
    assert comparable(one.rows) == comparable(res.rows)
    W._local.entry = None
    back = {i: W.run_row(spec, i) for i in reversed(range(spec.runs))}
    assert comparable(back) == comparable(read_rows(tmp / "two" / "runs.parquet"))


def test_killed_campaign_resumed_gives_the_same_table(tmp_path):
    """SIGKILL the campaign (and its workers) once the table holds a few runs, resume it
    from the CLI: the table equals the same runs flown straight through (in process). ~28 s:
    the ten runs are flown twice (killed and resumed through the CLI, then in process), and
    the CLI's Dask worker builds its controller once more."""
    spec = spec_of(tmp_path, runs=10, duration=30.0)  # ~1 s a run: the kill lands mid-way
    out = tmp_path / "killed"
    cmd = [*RADOPT, "campaign", spec.input_files[0], "--out", str(out), "--workers", "1"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    table = out / "runs.parquet"
    try:
        # wait for the event (two rows in the table), however long the workers' first
        # compile takes; the campaign ending first fails the test
        while not (table.is_file() and len(read_rows(table)) >= 2):
            if proc.poll() is not None:
                pytest.fail(f"campaign ended early: {proc.stderr.read().decode()[-2000:]}")
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its Dask workers, at once
        proc.wait()
    part = read_rows(table)
    assert 2 <= len(part) < spec.runs
    p = subprocess.run(
        [*cmd, "--resume", "--duration", "30", "--json"], env=env, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(p.stdout)["runs"] == spec.runs
    W._local.entry = None
    straight = {i: W.run_row(spec, i) for i in range(spec.runs)}
    assert comparable(read_rows(table)) == comparable(straight)
    events = [json.loads(x) for x in (out / "campaign.log").read_text().splitlines()]
    start = [e for e in events if e["event"] == "start"]
    assert start[-1]["resumed"] == len(part) and start[-1]["todo"] == spec.runs - len(part)


def test_resume_refuses_another_campaign(straight, tmp_path):
    spec, tmp, _ = straight
    other = spec_of(tmp_path, runs=6, extra=DISP.replace("sigma = 0.05", "sigma = 0.06"))
    with pytest.raises(InputError, match="same campaign"):
        run_campaign(other, tmp / "two", resume=True, progress=False)
    with pytest.raises(InputError, match="--resume"):
        run_campaign(spec, tmp / "two", progress=False)


def test_external_scheduler_gives_the_same_table(straight):
    spec, tmp, res = straight
    sf = tmp / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    dask = [PY, "-m", "distributed.cli.dask_scheduler"]
    sched = subprocess.Popen(
        [*dask, "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(sf),
         "--no-dashboard"],  # fmt: skip
        env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    worker = None
    try:
        while not sf.is_file():  # the event: the scheduler wrote its address
            assert sched.poll() is None, "dask scheduler ended before it wrote its file"
            time.sleep(0.2)
        worker = subprocess.Popen(
            [PY, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(sf),
             "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],  # fmt: skip
            env=env, start_new_session=True, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )  # fmt: skip
        address = json.loads(sf.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        ext = run_campaign(spec, tmp / "ext", scheduler=address, progress=False, plots=False)
    finally:
        for p in (worker, sched):
            if p is not None:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=30)
    assert comparable(ext.rows) == comparable(res.rows)
    workers = {r["worker"] for r in ext.rows.values()}
    assert len(workers) == 1 and str(os.getpid()) not in next(iter(workers))


def test_replay_equals_the_table_row(straight, tmp_path):
    spec, tmp, res = straight
    rid = 3
    rep = replay(tmp / "two", rid, tmp_path / "r3")
    assert rep["matches_table"], rep["differences"]
    row = res.rows[rid]
    assert rep["metrics"]["pointing_rms_arcsec"] == row["pointing_rms_arcsec"]
    assert (tmp_path / "r3" / "log.jsonl").is_file()
    with pytest.raises(InputError, match="no run 99"):
        replay(tmp / "two", 99)


def test_cli_campaign_json_and_replay(straight, tmp_path):
    spec, tmp, _ = straight
    out = tmp_path / "cli"
    cmd = [*RADOPT, "campaign", spec.input_files[0], "--runs", "2", "--workers", "1"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([*cmd, "--out", str(out), "--json"], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    rep = json.loads(p.stdout)
    assert rep["runs"] == 2 and rep["requirements"][0]["metric"] == "pointing_rms_arcsec"
    assert {k for k in rep["requirements"][0]} == {"metric", "max", "quantile", "value", "passed"}
    p = subprocess.run(
        [*RADOPT, "campaign", "replay", str(out), "1", "--json"],
        env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(p.stdout)["matches_table"] is True
    p = subprocess.run(
        [*RADOPT, "campaign", "replay", str(out), "1", "--runs", "3"],
        env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert p.returncode == 2 and "--runs" in p.stderr


# --- failures and statistics -----------------------------------------------------------------


def test_a_run_that_raises_is_recorded_and_the_campaign_goes_on(tmp_path, monkeypatch):
    from dask.distributed import Client

    spec = spec_of(tmp_path, runs=4, duration=5.0)
    real = W.fly

    def flaky(spec_, run_id, out_dir=None):
        if run_id == 2:
            raise RuntimeError("injected failure in run 2")
        return real(spec_, run_id, out_dir)

    monkeypatch.setattr(W, "fly", flaky)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        res = run_campaign(spec, tmp_path / "out", client=c, progress=False, plots=False)
    rows = res.rows
    assert rows[2]["status"] == "error" and "injected failure in run 2" in rows[2]["error"]
    assert all(rows[i]["status"] in ("ok", "degraded") for i in (0, 1, 3)), rows
    assert res.report["failed"] == 1 and res.report["completed"] == 3
    assert "injected" in (tmp_path / "out" / "failed" / "run_00002.txt").read_text()
    # a failed run counts against a requirement as +inf: at quantile 1 it fails it
    req = requirement_value([rows[i]["pointing_rms_arcsec"] for i in range(4)], 1.0)
    assert req is None


def test_statistics_and_requirement_values_by_hand():
    v = [1.0, 2.0, 3.0, 4.0]
    s = statistics(v + [None])
    assert s["mean"] == 2.5 and s["max"] == 4.0
    assert s["std"] == pytest.approx(math.sqrt(5 / 3))  # sum of squares 5, n - 1 = 3
    assert s["p50"] == 2.5  # linear between 2 and 3
    # "higher" order statistic: index ceil(0.5 * 3) = 2 -> 3.0; a failed run (None) is +inf
    assert requirement_value(v, 0.5) == 3.0
    assert requirement_value([1.0, None, 2.0, 3.0], 0.5) == 3.0
    assert requirement_value([1.0, None], 0.9) is None
    rows = {0: {"status": "ok", "m": 1.0}, 1: {"status": "error", "m": None}}
    from radopt.campaign.spec import CampaignSpec, Requirement

    spec = CampaignSpec(scenario="x", requirements=(Requirement("pointing_rms_arcsec", 1.0, 0.5),))
    rep = campaign_report(spec, {0: {"status": "ok", "pointing_rms_arcsec": 0.5}, **{1: rows[1]}},
                          Path("t"), 1.0, 2)  # fmt: skip
    assert rep["failed"] == 1 and rep["requirements"][0]["value"] is None
    assert rep["requirements"][0]["passed"] is False


def test_scheduler_file_and_address_reach_the_client(monkeypatch, tmp_path):
    """--scheduler takes a scheduler file (dask scheduler --scheduler-file) or an address."""
    import dask.distributed

    from radopt.campaign.runner import open_client

    seen = {}

    class FakeClient:
        def __init__(self, address=None, scheduler_file=None, timeout=None):
            seen.update(address=address, scheduler_file=scheduler_file)

    monkeypatch.setattr(dask.distributed, "Client", FakeClient)
    f = tmp_path / "sched.json"  # as `dask scheduler --scheduler-file` writes it
    f.write_text('{"type": "Scheduler", "address": "tcp://127.0.0.1:8787"}')
    open_client(scheduler=str(f))
    assert seen == {"address": "tcp://127.0.0.1:8787", "scheduler_file": None}
    open_client(scheduler="tcp://127.0.0.1:8786")
    assert seen == {"address": "tcp://127.0.0.1:8786", "scheduler_file": None}


def test_estimator_override_flies_on_the_truth(tmp_path):
    """[campaign] estimator = "truth": the runs' controllers see the true state, so the
    run reports no estimation figures; the scenario's own MEKF reports a knowledge error."""
    text = BASE.format(controller="pd", runs=1, duration=5.0)
    spec = load_campaign(
        write_campaign(
            tmp_path, text.replace("keep_worst = 1", 'keep_worst = 1\nestimator = "truth"')
        )
    )
    assert spec.estimator == "truth"
    row = W.run_row(spec, 0)
    assert row["knowledge_rms_arcsec"] is None and row["nees_mean"] is None
    mekf = W.run_row(load_campaign(write_campaign(tmp_path, text, "m.toml")), 0)
    assert mekf["knowledge_rms_arcsec"] > 0.1


def test_runs_whose_plant_fails_are_logged_in_full(tmp_path, monkeypatch):
    """A plant failure ends the run (status plant_failed, no metrics); the campaign re-flies
    it with full logs into failed/run_NNNNN/, the log ending where the plant failed."""
    from dask.distributed import Client

    import radopt.mpc.runner as runner_mod
    from radopt.errors import PlantError

    real = runner_mod.apply_command

    def failing(plant, x, u_sent, u_new, latency_s, params):
        if failing.calls.setdefault(id(plant), 0) >= 3:
            raise PlantError("injected: state left the model's range")
        failing.calls[id(plant)] += 1
        return real(plant, x, u_sent, u_new, latency_s, params)

    failing.calls = {}
    monkeypatch.setattr(runner_mod, "apply_command", failing)
    spec = spec_of(tmp_path, runs=2, duration=8.0)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        res = run_campaign(spec, tmp_path / "out", client=c, progress=False, plots=False)
    assert res.report["failed"] == 2 and res.report["completed"] == 0
    assert all(
        r["status"] == "plant_failed" and r["pointing_rms_arcsec"] is None
        for r in res.rows.values()
    )
    for i in range(2):
        log = tmp_path / "out" / "failed" / f"run_{i:05d}" / "log.jsonl"
        steps = [json.loads(x) for x in log.read_text().splitlines() if '"step"' in x]
        assert len(steps) == 3
        assert "injected" in (tmp_path / "out" / "failed" / f"run_{i:05d}.txt").read_text()
    assert res.report["requirements"][0]["value"] is None  # every run failed


def test_campaign_controllers_are_the_scenario_controllers(tmp_path):
    """[campaign] controller takes every controller a scenario flies (one list), and names
    the key when it is not one."""
    from radopt.mpc.registry import CONTROLLERS

    for name in CONTROLLERS:
        assert spec_of(tmp_path, controller=name).controller == name
    with pytest.raises(InputError, match="controller.*wheels"):
        spec_of(tmp_path, controller="wheels")


def test_a_dispersed_thermistor_noise_rebuilds_the_torque_level_controllers(tmp_path):
    """The torque-level power guard allows for the thermistors' noise, so runs with another
    sigma_K must not reuse a controller built for the first run's (the fingerprint differs)."""
    extra = '[[dispersions]]\nkey = "sensors.thermistors.sigma_K"\ndist = "uniform"\n'
    extra += "low = 0.002\nhigh = 0.02\n"
    spec = spec_of(tmp_path, runs=2, extra=extra)
    a, b = (scenario_for_run(spec, i) for i in range(2))
    assert a.sensors.thermistors.sigma_K != b.sensors.thermistors.sigma_K
    assert W.controller_fingerprint(spec, a) != W.controller_fingerprint(spec, b)
    plain = spec_of(tmp_path, runs=2)  # plant and star-tracker dispersions only: one build
    a, b = (scenario_for_run(plain, i) for i in range(2))
    assert W.controller_fingerprint(plain, a) == W.controller_fingerprint(plain, b)


def _campaign_with(tmp_path, disp: str, controller="full", extra="", scenario="hold_srp"):
    text = (
        f'[campaign]\nscenario = "{scenario}"\ncontroller = "{controller}"\nruns = 2\n'
        f"seed = 1\nduration_s = 5.0\n{extra}\n[[dispersions]]\n{disp}\n"
    )
    return write_campaign(tmp_path, text)


@pytest.mark.parametrize(
    "disp, extra, needle",
    [
        # the truth sensing has neither sensors nor a control filter
        (
            'key = "sensors.gyro.arw_rad_per_sqrt_s"\ndist = "uniform"\nlow = 0\nhigh = 1e-4',
            'estimator = "truth"\n',
            "flies on the truth",
        ),
        (
            'key = "control_filter.attitude_covariance_inflation"\ndist = "uniform"\nlow = 1\n'
            "high = 2",
            'estimator = "truth"\n',
            "which has no control filter",
        ),
    ],
)
def test_dispersions_that_do_nothing_in_the_scenario_are_named(tmp_path, disp, extra, needle):
    with pytest.raises(InputError, match=needle):
        load_campaign(_campaign_with(tmp_path, disp, extra=extra))


def test_a_control_filter_dispersion_with_the_filter_off_is_refused(tmp_path):
    from radopt.problems import copy_problem

    copy_problem("hold_srp", tmp_path)
    f = tmp_path / "hold_srp.toml"
    f.write_text(f.read_text() + "\n[control_filter]\nenabled = false\n")
    disp = (
        'key = "control_filter.rate_noise_radps_per_sqrt_s"\ndist = "uniform"\nlow = 0\nhigh = 1e-5'
    )
    with pytest.raises(InputError, match=r"control filter is off \(control_filter.enabled"):
        load_campaign(_campaign_with(tmp_path, disp, scenario=str(f)))


def test_pd_and_torque_dispersions_follow_the_controllers_that_read_them(tmp_path):
    """[pd] is every controller's (the backup): accepted under full; [torque] only under torque,
    where its draw reaches the run's settings."""
    pd = 'key = "pd.wn_radps"\ndist = "uniform"\nlow = 0.1\nhigh = 0.2'
    assert load_campaign(_campaign_with(tmp_path, pd)).dispersions[0].key == "pd.wn_radps"
    tq = 'key = "torque.w_tau"\ndist = "uniform"\nlow = 100\nhigh = 200'
    with pytest.raises(InputError, match=r"reads no \[torque\]"):
        load_campaign(_campaign_with(tmp_path, tq, controller="pd"))
    spec = load_campaign(_campaign_with(tmp_path, tq, controller="torque"))
    run = scenario_for_run(spec, 0)
    assert 100 <= run.torque.w_tau <= 200
