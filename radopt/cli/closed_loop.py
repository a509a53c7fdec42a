"""`radopt mpc`, `compare-controllers`, `summarize`, `bench mpc`: the closed loop.

The loaders are called through their module (`scenario.load_scenario`), so the library
function in place when the command runs is the one that runs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from radopt.cli.args import int_list
from radopt.cli.output import emit_json, fmt, interrupted
from radopt.cli.tables import (
    failures_text,
    fdir_lines,
    print_limits,
    print_pointing,
    print_step_and_limits,
)
from radopt.errors import InputError, PlantError, RadoptError
from radopt.mpc import scenario
from radopt.mpc.bench import bench_mpc, plot_horizon_sweep
from radopt.mpc.registry import COMPARED_CONTROLLERS, CONTROLLERS
from radopt.mpc.run_log import summarize_log
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.settings import NmpcSettings
from radopt.outdir import locked_out_dir
from radopt.problems import resolve_problem


def _scenario(args: argparse.Namespace):
    """The scenario of `mpc` / `compare-controllers`: FILE, --duration, --estimator."""
    return scenario.load_scenario(
        resolve_problem(args.file, kind="scenario"),
        duration_s=args.duration,
        duration_name="--duration",
        estimator=args.estimator,
    )


def cmd_mpc(args: argparse.Namespace) -> int:
    if args.controller not in CONTROLLERS:
        raise InputError(
            f"--controller must be one of {', '.join(CONTROLLERS)}, got {args.controller!r}"
        )
    sc = _scenario(args)
    out = args.out or f"results/{sc.name}_{args.controller}"
    with locked_out_dir(out):
        try:
            run = run_closed_loop(sc, args.controller, out, progress=not args.json)
        except KeyboardInterrupt as exc:
            interrupted(exc, f"summary of the steps done in {out}/summary.json")
            raise
    s = dict(run.summary, out_dir=str(out))
    if args.json:
        emit_json(s)
    else:
        status = s.get("status", "ok")
        print(
            f"{s['scenario']} with {s['controller']}: {s['steps']} steps of {s['dt_s']:g} s"
            + ("" if status == "ok" else f"; status {status}")
        )
        print(
            f"  pointing over the hold window {s['hold_window_s']}: RMS "
            f"{fmt(s['pointing_rms_arcsec'])} arcsec, max {fmt(s['pointing_max_arcsec'])} "
            "arcsec"
            + ("" if s.get("pointing_kind", "attitude") == "attitude" else " (spin-axis error)")
        )
        if s.get("steady_window_s"):
            print(
                f"  steady state {s['steady_window_s']} (last half of the window): RMS "
                f"{fmt(s['steady_pointing_rms_arcsec'])} arcsec, max "
                f"{fmt(s['steady_pointing_max_arcsec'])} arcsec; rate error RMS "
                f"{fmt(s['steady_rate_error_rms_radps'], '.3g')} rad/s"
            )
        print_step_and_limits(s)
        if (e := s.get("estimation")) is not None:
            print(
                f"  knowledge ({e['estimator']}): RMS "
                + "/".join(fmt(v, ".3g") for v in e["knowledge_rms_arcsec"])
                + f" arcsec (x/y/z), max {fmt(e['knowledge_max_arcsec'], '.3g')}; filter "
                "sigma "
                + "/".join(fmt(v, ".3g") for v in e["filter_sigma_arcsec"])
                + f" arcsec, NEES {fmt(e['nees_mean'], '.3g')}"
            )
        print_pointing(s.get("pointing"))
        if (ft := failures_text(s)) is not None:
            print(ft)
        for line in fdir_lines(s):
            print(line)
        print_limits(s.get("limits"))
        print(
            f"outputs in {out}/ (summary.json, log.jsonl, run.npz, closed_loop.png, pointing.png"
            + (", fdir.png" if any(str(f).endswith("fdir.png") for f in s["figures"]) else "")
            + ")"
        )
    if s.get("status") == "plant_failed":
        raise PlantError(s["error"])
    if s.get("status") == "limits_violated":
        raise RadoptError(limits_violated_text(s))
    return 0


_LIMIT_NAMES = {
    "dT_K": ("pair |dT|", "K"),
    "power_W": ("TED power", "W"),
    "current_A": ("TED current", "A"),
}


def limits_violated_text(summary: dict) -> str:
    """One line naming each hard limit a run broke, its worst value and when."""
    parts = []
    for key, v in (summary.get("limits_violated") or {}).items():
        what, unit = _LIMIT_NAMES.get(key, (key, ""))
        parts.append(
            f"{what} {v['worst']:.6g} {unit} > {v['limit']:g} {unit} "
            f"({100 * v['excess_rel']:.3g} % over, t = {v['t_s']:g} s)"
        )
    who = summary.get("controller", "the controller")
    return f"{who}: the plant broke its hard limits: " + "; ".join(parts)


def cmd_compare_controllers(args: argparse.Namespace) -> int:
    names = COMPARED_CONTROLLERS
    if args.controllers is not None:
        names = tuple(n.strip() for n in args.controllers.split(","))
        bad = [n for n in names if n not in CONTROLLERS]
        if bad or not names:
            raise InputError(
                f"--controllers: expected comma-separated names from {', '.join(CONTROLLERS)}, "
                f"got {args.controllers!r}"
            )
    sc = _scenario(args)
    rows = []
    runs = {}
    base = args.out or f"results/{sc.name}_compare"
    with locked_out_dir(base):
        for c in names:
            out = f"{base}/{c}"
            try:
                runs[c] = run_closed_loop(sc, c, out, progress=not args.json)
                rows.append(runs[c].summary)
            except KeyboardInterrupt as exc:
                interrupted(exc, f"summary of the steps done in {out}/summary.json")
                raise
        from radopt.mpc.plots import plot_compare

        figure = str(plot_compare(runs, sc, f"{base}/compare_controllers.png"))
    failed = [r for r in rows if r.get("status") == "plant_failed"]
    broke = [r for r in rows if r.get("status") == "limits_violated"]
    plant_error = (
        RadoptError(f"controller {failed[0]['controller']}: {failed[0]['error']}")
        if failed
        else (RadoptError(limits_violated_text(broke[0])) if broke else None)
    )
    if args.json:
        emit_json({"scenario": sc.name, "controllers": rows, "figure": figure})
        if plant_error is not None:
            raise plant_error
        return 0
    print(
        f"{sc.name}: hold window {list(sc.hold_window_s)} s, estimator {sc.estimator.type} "
        "(pointing: true attitude vs reference; knowledge: estimate vs truth, RMS of the "
        "angle)"
    )
    print(
        f"{'controller':<11}{'RMS arcsec':>12}{'max arcsec':>12}{'know. RMS':>11}"
        f"{'ratio':>7}{'LOS RMS':>9}{'LOS know':>10}{'LOS ratio':>10}{'median ms':>11}"
        f"{'p95 ms':>9}{'fallbacks':>10}{'peak mW':>9}{'max dT K':>10}"
    )
    for r in rows:
        st = r["solve_time_ms"]
        e = r.get("estimation")
        know = None if e is None else math.sqrt(sum(v * v for v in e["knowledge_rms_arcsec"]))
        ratio = None
        if know and r["pointing_rms_arcsec"] is not None:
            ratio = r["pointing_rms_arcsec"] / know
        los = (r.get("pointing") or {}).get("los") or {}
        l_p, l_k = los.get("rms_arcsec"), los.get("knowledge_rms_arcsec")
        l_r = l_p / l_k if l_p is not None and l_k else None
        print(
            f"{r['controller']:<11}{fmt(r['pointing_rms_arcsec']):>12}"
            f"{fmt(r['pointing_max_arcsec']):>12}{fmt(know, '.3g'):>11}"
            f"{fmt(ratio, '.2f'):>7}{fmt(l_p, '.3g'):>9}{fmt(l_k, '.3g'):>10}"
            f"{fmt(l_r, '.2f'):>10}{fmt(st['median'], '.3g'):>11}"
            f"{fmt(st['p95'], '.3g'):>9}{r['fallbacks']:>10d}"
            f"{fmt(r['peak_power_W'], '.3g', 1e3):>9}{fmt(r['max_abs_dT_K'], '.3g'):>10}"
        )
    if rows and (ft := failures_text(rows[0])) is not None:
        print(f"status {rows[0].get('status')}:{ft}")
    print(f"overlay figure {figure}; each controller's outputs in {base}/<controller>/")
    if plant_error is not None:
        raise plant_error
    return 0


def cmd_bench_mpc(args: argparse.Namespace) -> int:
    h = NmpcSettings.keys()["nmpc.horizon"]  # the sweep's horizons: what a file may set
    horizons = (
        tuple(int_list(args.horizons, "--horizons", int(h.lo), int(h.hi))) if args.horizons else ()
    )
    if args.plot and not horizons:
        raise InputError("--plot draws the horizon sweep: give --horizons too")
    sc = scenario.load_scenario(resolve_problem(args.file or "hold_srp", kind="scenario"))
    d = bench_mpc(
        sc,
        steps=args.steps,
        ipopt_steps=args.ipopt_steps,
        sweep=bool(horizons),
        sweep_horizons=horizons,
        sweep_steps=args.sweep_steps,
        dense_max_horizon=args.dense_max_horizon,
        with_peers=args.peers,
        busy=args.busy,
        loop_steps=args.loop_steps,
    )
    if horizons and args.plot:
        plot_horizon_sweep(d["horizon_sweep"], args.plot)
    if args.json:
        emit_json(d)
        return 0
    print(f"median controller step on {sc.name} (first step excluded):")
    print(f"  full NMPC (RTI):         {d['full_nmpc_median_ms']:.3g} ms")
    print(
        f"    in the whole loop:     {d['full_nmpc_in_loop_median_ms']:.3g} ms over "
        f"{d['full_nmpc_in_loop_steps']} steps ({d['full_nmpc_in_loop_over_tight']:.2f}x; "
        "what `radopt mpc` reports; target <= 1.5x)"
    )
    print(
        f"  full-dense (same NLP):   {d['full_dense_median_ms']:.3g} ms "
        f"({d['full_dense_over_full_nmpc']:.1f}x the full NMPC)"
    )
    print(
        f"  IPOPT, same NLP:         {d['ipopt_median_ms']:.3g} ms "
        f"({d['ipopt_over_full_nmpc']:.1f}x the RTI step; target >= 20x)"
    )
    print(
        f"  torque MPC + allocator:  {d['torque_mpc_median_ms']:.3g} ms "
        f"(full NMPC is {d['full_nmpc_over_torque_mpc']:.1f}x this; target >= 5x)"
    )
    print(f"  PD + allocator:          {d['pd_median_ms']:.3g} ms")
    for kind in ("dense", "structured") if horizons else ():
        row = ", ".join(
            f"N={p['horizon']} skipped"
            if p.get("skipped")
            else f"N={p['horizon']} {p['step_median_ms']:.3g} ms (set-up {p['setup_s']:.3g} s)"
            for p in d["horizon_sweep"][kind]
        )
        print(f"  horizon sweep, {kind}: {row}")
    if "busy_machine" in d:
        b = d["busy_machine"]
        print(
            f"  with {b['n_busy']} CPU-bound processes: {b['busy_median_ms']:.3g} ms back to back "
            f"({b['busy_over_idle']:.2f}x idle), {b['busy_paced_median_ms']:.3g} ms paced "
            f"({b['busy_paced_over_idle']:.2f}x idle; target <= 1.5x)"
        )
    m = d["machine"]
    print(f"  machine: load {m['load_1min']:.2f} (1 min) on {m['cpus']} CPUs")
    return 0


def cmd_summarize(args: argparse.Namespace) -> int:

    path = Path(args.log)
    if not path.is_file():
        raise InputError(f"{path}: log not found (expected a run's log.jsonl)")
    try:
        s = summarize_log(path)
    except UnicodeError:
        raise InputError(f"{path}: not a text log") from None
    if args.json:
        emit_json(s)
        return 0
    print(f"{path}: {s['scenario']} with {s['controller']}, {s['steps']} steps, {s['status']}")
    if s["error"]:
        print(f"  the run ended: {s['error']}")
    if s["skipped_lines"]:
        print(f"  {s['skipped_lines']} damaged or incomplete line(s) skipped")
    print(
        f"  pointing over the hold window: RMS {fmt(s['pointing_rms_arcsec'])} arcsec, max "
        f"{fmt(s['pointing_max_arcsec'])} arcsec"
    )
    print_step_and_limits(s)
    return 0
