"""`radopt geometry`, `allocate`, `allocators compare | list`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from radopt.allocation import (
    DEFAULT_METHOD,
    available_methods,
    controllability,
    exact_methods,
    make_allocator,
    problem_from_spacecraft,
)
from radopt.allocation.compare import check_methods, compare_allocators
from radopt.cli.args import parse_failed, parse_floats, spacecraft_file
from radopt.cli.output import emit_json
from radopt.errors import InputError
from radopt.spacecraft.geometry import geometry_report
from radopt.spacecraft.loader import knudsen_warnings, load_spacecraft


def cmd_geometry(args: argparse.Namespace) -> int:
    sc = load_spacecraft(spacecraft_file(args.spacecraft))
    rep = geometry_report(sc)

    kn_warn = knudsen_warnings(sc.pairs, sc.sink_temperature_K, Path(sc.source).name)
    if args.plot:
        from radopt.allocation.plots import plot_geometry

        plot_geometry(sc, args.plot)
    if args.json:
        d = rep.to_dict()
        d["spacecraft"] = sc.name
        d["faces"] = sc.faces()
        d["warnings"] = kn_warn
        emit_json(d)
        return 0
    print(f"{sc.name}: {sc.n_pairs} pairs, dT_max {rep.dT_max_K:g} K, P_max {rep.power_max_W:g} W")
    for msg in kn_warn:
        print(f"WARNING: {msg}")
    print("B [N m/K], one row per body axis, one column per pair:")
    for axis, row in zip("xyz", rep.B_Nm_per_K, strict=True):
        print(f"  {axis}: " + " ".join(f"{v:+.2e}" for v in row))
    print("singular values [N m/K]: " + ", ".join(f"{v:.3e}" for v in rep.singular_values))
    print(
        "pure-axis torque authority at dT_max [N m]: "
        + ", ".join(f"{a}={v:.3e}" for a, v in zip("xyz", rep.axis_authority_Nm, strict=True))
    )
    if args.plot:
        print(f"picture written to {args.plot}")
    return 0


def cmd_allocate(args: argparse.Namespace) -> int:
    import numpy as np

    tau = np.array(parse_floats(args.torque, "--torque", 3))
    if not np.all(np.isfinite(tau)):
        raise InputError(f"--torque must be finite, got {args.torque!r}")
    sc = load_spacecraft(spacecraft_file(args.spacecraft))
    failed = parse_failed(args.failed)
    try:
        prob = problem_from_spacecraft(sc, failed=failed)
    except InputError as exc:  # a pair index out of range, listed twice, or all of them
        raise InputError(f"--failed: {exc}") from None
    ctrl = controllability(prob)
    alloc = make_allocator(prob, args.method)
    try:
        res = alloc.solve(tau)
    except InputError as exc:  # an absurd magnitude: name the argument
        raise InputError(f"--torque: {exc}") from None
    if args.json:
        d = res.to_dict()
        d["failed"] = failed
        d["controllability"] = ctrl.to_dict()
        emit_json(d)
        return 0 if res.ok else 1
    print(
        f"method {res.method}: {res.status.value} in {res.solve_time_us:.1f} us "
        f"({res.iterations} iterations)"
    )
    print("u_K: " + " ".join(f"{v:+.4f}" for v in res.u_K))
    print(f"torque commanded [N m]: {np.array2string(res.torque_cmd_Nm, precision=4)}")
    print(f"torque achieved  [N m]: {np.array2string(res.torque_Nm, precision=4)}")
    print(f"torque error {res.torque_error_Nm:.3e} N m; attainable: {res.attainable}")
    if not res.attainable:
        de = res.direction_error_rad
        print(
            f"  degraded: magnitude lost {100 * res.magnitude_lost:.2f} %, direction error "
            + ("undefined (no torque achieved)" if de is None else f"{np.degrees(de):.3f} deg")
        )
    print(
        f"power {res.power_W:.5f} W (bound {res.power_bound_W:.5f} W, limit "
        f"{prob.power_max_W:g} W{', active' if res.power_active else ''})"
    )
    if ctrl.rank < 3:
        print(
            f"WARNING: {3 - ctrl.rank} direction(s) uncontrollable with the failed pairs: "
            + "; ".join(np.array2string(d, precision=3) for d in ctrl.uncontrollable_directions)
        )
    return 0 if res.ok else 1


def cmd_allocators_compare(args: argparse.Namespace) -> int:
    if args.n < 1:
        raise InputError(f"--n must be >= 1, got {args.n}")
    sc = load_spacecraft(spacecraft_file(args.spacecraft))
    prob = problem_from_spacecraft(sc)
    methods = None
    if args.methods is not None:
        methods = [m.strip() for m in args.methods.split(",")]
        try:
            if not all(methods):
                raise InputError(f"methods: expected comma-separated names, got {args.methods!r}")
            check_methods(methods)
        except InputError as exc:  # name the argument
            raise InputError(f"--{exc}") from None
    cmp = compare_allocators(
        prob,
        n=args.n,
        methods=methods,
        seed=args.seed,
        progress=not args.json and sys.stderr.isatty(),
    )
    if args.plot:
        from radopt.allocation.plots import plot_comparison

        plot_comparison(cmp, args.plot)
    if args.json:
        emit_json(cmp.to_dict())
        return 0
    print(
        f"{cmp.n_torques} torques, {100 * cmp.share_outside:.0f} % outside the attainable "
        f"set; errors against {cmp.reference_method}"
    )
    print(
        f"{'method':<16}{'exact':>6}{'median us':>11}{'p99 us':>10}{'success':>9}"
        f"{'rel err':>10}{'obj excess':>11}{'violation':>11}{'max P [W]':>11}"
    )
    for m in cmp.methods:
        print(
            f"{m.name:<16}{'yes' if m.exact else 'no':>6}{m.median_us:>11.1f}{m.p99_us:>10.1f}"
            f"{100 * m.success_rate:>8.0f}%{m.max_rel_torque_error:>10.1e}"
            f"{m.max_rel_objective_excess:>11.1e}{m.max_violation:>11.1e}{m.max_power_W:>11.4f}"
        )
    return 0


def cmd_allocators_list(args: argparse.Namespace) -> int:
    names, exact = available_methods(), set(exact_methods())
    if args.json:
        emit_json(
            {
                "default_method": DEFAULT_METHOD,
                "methods": [{"name": n, "exact": n in exact} for n in names],
            }
        )
    else:
        for n in names:
            print(
                f"{n}{' (default)' if n == DEFAULT_METHOD else ''}"
                f"{'' if n in exact else ' [not exact]'}"
            )
    return 0
