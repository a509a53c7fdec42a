"""Step-time comparison of the controllers on the hold scenario's NLP, in one run.

`bench_mpc` gives the median steps of the full NMPC ("full": stage-wise, compiled, structured
QP), the same NLP through the dense route ("full-dense") and through IPOPT, and the
torque-level MPC; `horizon_sweep` the step median, set-up time and memory of the dense and
the structured NMPC against the horizon N; `busy_machine` the full NMPC's step with other
CPU-bound processes running; `peers` what else was (or could not) be run side by side.
"""

from __future__ import annotations

import dataclasses
import gc
import importlib.util
import os
import time

import numpy as np

from radopt.mpc.nmpc import FullNMPC
from radopt.mpc.nmpc_structured import StructuredNMPC
from radopt.mpc.runner import make_controller, run_closed_loop
from radopt.mpc.scenario import MpcScenario

SWEEP_HORIZONS = (10, 20, 40, 80)
DENSE_MAX_HORIZON = 40
"""The dense NMPC's set-up and memory grow as N^2 (N = 80 needs ~10 GB): the sweep skips it
above this horizon unless told otherwise."""


def _short(sc: MpcScenario, steps: int) -> MpcScenario:
    return dataclasses.replace(sc, duration_s=steps * sc.dt_s, hold_window_s=(0.0, steps * sc.dt_s))


def _median_ms(r) -> float:
    t = r.solve_ms[1:]
    t = t[np.isfinite(t)]
    return float(np.median(t)) if t.size else float("nan")


def _rss_MB() -> float | None:
    """Resident memory of this process now (Linux /proc), MB; None elsewhere."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return None


def _peak_rss_MB() -> float | None:
    """Peak resident memory of this process so far, MB (None where unknown)."""
    try:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3  # KB on Linux
    except (ImportError, OSError):  # pragma: no cover
        return None


def machine_load() -> dict:
    """Load averages (1, 5, 15 min) and the CPU count: the conditions of a measurement."""
    try:
        la = os.getloadavg()
    except OSError:  # pragma: no cover - not on Linux/macOS
        la = (float("nan"),) * 3
    return {"load_1min": la[0], "load_5min": la[1], "load_15min": la[2], "cpus": os.cpu_count()}


BUSY_PAUSE_S = 0.05
"""Pause before each step in the paced busy-machine run: the controller sleeps between
steps as a real-time loop does (a 1 s interval leaves it idle ~99 % of the time)."""


def _paced(ctrl, pause_s: float):
    """ctrl with a sleep before every step (the step's own timing is unchanged)."""
    step = ctrl.step

    def paced_step(*a, **k):
        time.sleep(pause_s)
        return step(*a, **k)

    ctrl.step = paced_step
    return ctrl


def _spin_processes(n: int) -> list:
    """n CPU-bound processes (busy loops), started now; stop them with _stop."""
    import subprocess
    import sys

    return [
        subprocess.Popen([sys.executable, "-c", "while True: pass"], stdin=subprocess.DEVNULL)
        for _ in range(n)
    ]


def _stop(procs: list) -> None:
    for p in procs:
        p.kill()
    for p in procs:
        p.wait()


def busy_machine(sc: MpcScenario, steps: int = 40, n_busy: int = 2) -> dict:
    """The full NMPC's median step on this machine as it is, then with n_busy CPU-bound
    processes running, back to back (the closed loop flown flat out) and paced (a sleep
    before each step, as a real-time loop has): ms and ratios to the idle step.
    """

    short = _short(sc, steps)

    def median(paced: bool) -> float:
        ctrl = make_controller(sc, "full")
        if paced:
            _paced(ctrl, BUSY_PAUSE_S)
        return _median_ms(run_closed_loop(short, ctrl, progress=False))

    out: dict = {"n_busy": n_busy, "steps": steps, "pause_s": BUSY_PAUSE_S}
    out["idle_median_ms"] = median(False)
    out["idle_paced_median_ms"] = median(True)
    procs = _spin_processes(n_busy)
    try:
        time.sleep(0.5)
        out["machine_busy"] = machine_load()
        out["busy_median_ms"] = median(False)
        out["busy_paced_median_ms"] = median(True)
    finally:
        _stop(procs)
    out["busy_over_idle"] = out["busy_median_ms"] / out["idle_median_ms"]
    out["busy_paced_over_idle"] = out["busy_paced_median_ms"] / out["idle_paced_median_ms"]
    return out


def _build(sc: MpcScenario, kind: str, horizon: int, **kw):
    nm = dataclasses.replace(sc.nmpc, horizon=horizon)
    m, p, dt = sc.model, sc.controller_params, sc.dt_s
    if kind == "dense":
        return FullNMPC(m, p, nm, control_dt_s=dt)
    if kind == "sqp-rti":
        return FullNMPC(m, p, nm, mode="sqp-rti", control_dt_s=dt)
    return StructuredNMPC(m, p, nm, control_dt_s=dt, **kw)


def time_controller(sc: MpcScenario, kind: str, horizon: int, steps: int, **kw) -> dict:
    """Set-up (s), memory added by the set-up (MB) and closed-loop step median (ms)."""
    gc.collect()
    rss0 = _rss_MB()
    t0 = time.perf_counter()
    ctrl = _build(sc, kind, horizon, **kw)
    setup_s = time.perf_counter() - t0
    rss1 = _rss_MB()
    r = run_closed_loop(_short(sc, steps), ctrl, progress=False)
    t = r.solve_ms[1:]
    t = t[np.isfinite(t)]
    out = {
        "horizon": horizon,
        "step_median_ms": _median_ms(r),
        # the worst step says whether the horizon is real-time at the model interval
        "step_p95_ms": float(np.percentile(t, 95)) if t.size else float("nan"),
        "step_max_ms": float(t.max()) if t.size else float("nan"),
        "setup_s": setup_s,
        # resident memory the set-up left, and the process's peak so far (the sweep runs the
        # structured NMPC first at each horizon, so a jump in the peak is the dense one's)
        "memory_MB": None if rss0 is None or rss1 is None else max(rss1 - rss0, 0.0),
        "peak_rss_MB": _peak_rss_MB(),
        "steps": int(len(r.solve_ms) - 1),
        "fallbacks": r.summary["fallbacks"],
        "pointing_rms_arcsec": r.summary["pointing_rms_arcsec"],
    }
    if hasattr(ctrl, "compiled"):
        # code generation + C compile inside setup_s, and whether the library came from the
        # on-disk cache (then only the code generation, to hash the source, is paid)
        out["compiled"] = bool(ctrl.compiled)
        out["compile_s"] = float(ctrl.compile_s)
        out["library_cached"] = bool(ctrl.compile_cached)
    del ctrl, r
    gc.collect()
    return out


def horizon_sweep(
    sc: MpcScenario,
    horizons=SWEEP_HORIZONS,
    steps: int = 10,
    dense_max_horizon: int = DENSE_MAX_HORIZON,
    progress: bool = False,
) -> dict:
    """Step median, set-up and memory of the dense and structured NMPC at each horizon.

    Each point flies `steps` control intervals of the scenario closed loop (the first step
    left out of the median). The dense NMPC is skipped above dense_max_horizon (null).
    """
    out: dict = {"horizons": list(horizons), "steps": steps, "dense": [], "structured": []}
    for n in horizons:
        for kind in ("structured", "dense"):
            if kind == "dense" and n > dense_max_horizon:
                out[kind].append({"horizon": n, "skipped": True})
                continue
            if progress:
                print(f"  horizon {n}: {kind} ...", flush=True)
            out[kind].append(time_controller(sc, kind, n, steps))
    for kind in ("dense", "structured"):
        pts = [d for d in out[kind] if not d.get("skipped")]
        if len(pts) >= 2:
            n = np.log([d["horizon"] for d in pts])
            t = np.log([d["step_median_ms"] for d in pts])
            out[f"{kind}_exponent"] = float(np.polyfit(n, t, 1)[0])
        base = next((d for d in pts if d["horizon"] == 10), None)
        n40 = next((d for d in pts if d["horizon"] == 40), None)
        if base and n40:
            out[f"{kind}_n40_over_n10"] = n40["step_median_ms"] / base["step_median_ms"]
    return out


ACADOS_RESULTS = "results/bench_acados.json"


def acados_peer(path: str = ACADOS_RESULTS) -> dict:
    """acados RTI as measured by benchmarks/bench_acados.py (its own venv: the acados wheel
    vendors another CasADi), or why there is no measurement."""
    import json
    from pathlib import Path

    have = any(importlib.util.find_spec(m) is not None for m in ("acados_template", "acados"))
    note = (
        "acados RTI (partial condensing + HPIPM, full condensing + qpOASES) on the same NLP: "
        "benchmarks/bench_acados.py, run with a separate venv holding comma-deps-acados"
    )
    try:
        res = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {"status": "installed, not measured" if have else "not installed", "note": note}
    if isinstance(res, dict) and res.get("status") != "ok":
        res = res.get("last_measurement") or {}
    if not isinstance(res, dict) or res.get("status") != "ok":
        return {"status": "not installed", "note": note, "source": path}
    keys = ("median_ms", "p95_ms", "acados_time_tot_median_ms", "pointing_rms_arcsec")
    return {
        "status": "measured in another process (not this run)",
        "note": note,
        "source": path,
        "date_utc": res.get("date_utc"),
        "machine": res.get("machine_before"),
        "controllers": {
            k: {f: d.get(f) for f in keys} for k, d in res.get("controllers", {}).items()
        },
    }


def peers(sc: MpcScenario, steps: int, horizon: int | None = None) -> dict:
    """Other NMPC engines side by side (same model, horizon, scenario) or why not."""
    out: dict = {}
    h = horizon or sc.nmpc.horizon
    import casadi as ca

    if ca.has_conic("hpipm"):
        d = time_controller(sc, "structured", h, steps, qp="hpipm")
        out["full_hpipm"] = {"status": "ok", **d}
    else:
        out["full_hpipm"] = {"status": "not available in this casadi build"}
    out["acados"] = acados_peer()
    d = time_controller(sc, "sqp-rti", h, steps)
    out["casadi_sqpmethod_rti"] = {
        "status": "ok",
        "note": "CasADi sqpmethod, one Gauss-Newton iteration a step, OSQP (eps 1e-8), the "
        "same NLP (the dense route's expressions)",
        **d,
    }
    return out


def bench_mpc(
    sc: MpcScenario,
    steps: int = 40,
    ipopt_steps: int = 15,
    progress: bool = False,
    sweep: bool = False,
    sweep_horizons=SWEEP_HORIZONS,
    sweep_steps: int = 10,
    dense_max_horizon: int = DENSE_MAX_HORIZON,
    with_peers: bool = False,
    busy: int = 0,
    loop_steps: int | None = None,
) -> dict:
    """Median step times (ms) of the full NMPC, its dense route, IPOPT on the same NLP, torque
    MPC + allocator; with sweep, the horizon sweep; with with_peers, the peers; with busy > 0,
    the full NMPC's step with that many CPU-bound processes running (busy_machine).

    full_nmpc_median_ms is the short tight run's; full_nmpc_in_loop_median_ms the median over
    the whole scenario flown as `radopt mpc` flies it (the number its summary reports; its
    first loop_steps steps when given).

    Each controller flies the first `steps` seconds of the scenario closed loop (IPOPT fewer,
    it is slow); the first step (set-up, JIT) is left out of the medians.
    """
    if busy < 0:
        raise ValueError(f"busy: the number of CPU-bound processes must be >= 0, got {busy}")
    out: dict = {"machine": machine_load()}
    runs = {
        "full_nmpc": ("full", steps),
        "full_dense": ("full-dense", steps),
        "ipopt": ("full-ipopt", ipopt_steps),
        "torque_mpc": ("torque", steps),
        "pd": ("pd", steps),
    }
    setup: dict = {}
    for key, (ctrl, k) in runs.items():
        t0 = time.perf_counter()
        r = run_closed_loop(_short(sc, k), ctrl, progress=progress)
        wall = time.perf_counter() - t0
        out[f"{key}_median_ms"] = _median_ms(r)
        out[f"{key}_steps"] = int(len(r.solve_ms) - 1)
        out[f"{key}_fallbacks"] = r.summary["fallbacks"]
        # set-up: the run's wall time less its steps (plant and logging included: an upper bound)
        setup[key] = max(wall - float(np.nansum(r.solve_ms)) / 1e3, 0.0)
    out["setup_s"] = setup
    # the whole scenario, as `radopt mpc` flies it (the figure its summary.json reports in
    # solve_time_ms); the same loop as the short run, over all of the scenario's events
    whole = run_closed_loop(
        sc if loop_steps is None else _short(sc, loop_steps), "full", progress=progress
    )
    out["full_nmpc_in_loop_median_ms"] = _median_ms(whole)
    out["full_nmpc_in_loop_steps"] = int(len(whole.solve_ms) - 1)
    out["full_nmpc_in_loop_over_tight"] = (
        out["full_nmpc_in_loop_median_ms"] / out["full_nmpc_median_ms"]
    )
    out["ipopt_over_full_nmpc"] = out["ipopt_median_ms"] / out["full_nmpc_median_ms"]
    out["full_nmpc_over_torque_mpc"] = out["full_nmpc_median_ms"] / out["torque_mpc_median_ms"]
    out["full_dense_over_full_nmpc"] = out["full_dense_median_ms"] / out["full_nmpc_median_ms"]
    if sweep:
        out["horizon_sweep"] = horizon_sweep(
            sc, sweep_horizons, sweep_steps, dense_max_horizon, progress=progress
        )
    if with_peers:
        out["peers"] = peers(sc, steps)
    if busy:
        out["busy_machine"] = busy_machine(sc, steps, n_busy=busy)
    out["machine_after"] = machine_load()
    return out


def plot_horizon_sweep(sweep: dict, path) -> None:
    """Step median against the horizon, dense and structured, log-log, with N and N^3 guides."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for kind, label, mk in (
        ("dense", "full-dense", "o-"),
        ("structured", "full (structured)", "s-"),
    ):
        pts = [d for d in sweep[kind] if not d.get("skipped")]
        if pts:
            ax.plot(
                [d["horizon"] for d in pts], [d["step_median_ms"] for d in pts], mk, label=label
            )
    pts = [d for d in sweep["structured"] if not d.get("skipped")]
    if pts and all("step_max_ms" in d for d in pts):
        ax.plot(
            [d["horizon"] for d in pts],
            [d["step_max_ms"] for d in pts],
            "s--",
            mfc="none",
            color="C1",
            label="full (structured), worst step",
        )
    if pts:
        n0, t0 = pts[0]["horizon"], pts[0]["step_median_ms"]
        ns = np.array(sweep["horizons"], dtype=float)
        ax.plot(ns, t0 * ns / n0, ":", color="0.5", label="~N")
    ax.axhline(1000.0, color="0.7", lw=0.8)
    ns = [int(n) for n in sweep["horizons"]]
    ax.text(ns[-1], 800, "1 s interval", color="0.5", fontsize=8, ha="right", va="top")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(ns)
    ax.set_xticklabels([str(n) for n in ns])
    ax.minorticks_off()
    ax.set_xlabel("horizon N (intervals)")
    ax.set_ylabel("step (ms): median, and worst for full")
    ax.set_title("full NMPC step against the horizon")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
