"""The text tables of the commands' summaries (limits, failures, steps, pointing indices,
campaign statistics)."""

from __future__ import annotations

from radopt.cli.output import fmt
from radopt.scenario import limits_text


def print_limits(limits: dict | None) -> None:
    """The limits in force and where each came from (text output)."""
    if not limits:
        return

    print("  limits: " + "; ".join(limits_text(limits)))


def failures_text(s: dict) -> str | None:
    """One line on failed pairs and lost directions, None when no pair failed."""
    f = s.get("failures") or {}
    if not f.get("failed_pairs"):
        return None
    txt = f"  failed pairs {f['failed_pairs']}: rank {f['rank']}"
    if f["rank"] < 3:
        dirs = "; ".join(
            "[" + ", ".join(f"{c:+.3f}" for c in d) + "]" for d in f["lost_directions"]
        )
        txt += f", {3 - f['rank']} direction(s) lost: {dirs}"
    return txt


def fdir_lines(s: dict) -> list[str]:
    """The fault monitor's decisions and how they scored (summary "fdir"), one line each;
    none when nothing was injected or decided."""
    f = s.get("fdir") or {}
    if not f.get("faults") and not f.get("detections"):
        return []
    out = [
        f"  fault monitor ({f['monitor']}): {len(f['detections'])} decision(s), "
        f"{f['false_alarms']} false alarm(s)"
    ]
    for row, p in zip(f["faults"], f["pointing"], strict=True):
        where = "" if row.get("pair") is None else f" pair {row['pair']}{row.get('vane') or ''}"
        if row["detected_t_s"] is None:
            out.append(f"    {row['kind']}{where} at {row['t_s']:g} s: not detected")
            continue
        ok = "right" if row["isolated_correctly"] else f"wrong: {row['isolated_as']}"
        back = p.get("recovered")
        rec = "" if back is None else f"; pointing {'back' if back else 'not back'} within 1.5x"
        out.append(
            f"    {row['kind']}{where} at {row['t_s']:g} s: detected after "
            f"{row['detection_delay_s']:g} s, isolated {ok}{rec}"
        )
    return out


def print_step_and_limits(s: dict) -> None:
    """The controller-step and power/dT lines of a run summary (mpc and summarize)."""
    st = s["solve_time_ms"]
    print(
        f"  controller step: median {fmt(st['median'], '.3g')} ms, p95 "
        f"{fmt(st['p95'], '.3g')} ms, max {fmt(st['max'], '.3g')} ms; fallbacks "
        f"{s['fallbacks']} {s['fallback_reasons'] or ''}"
    )
    print(
        f"  peak power {fmt(s['peak_power_W'], '.3g', 1e3)} mW, max |dT| "
        f"{fmt(s['max_abs_dT_K'], '.3g')} K"
    )


def print_pointing(p: dict | None) -> None:
    """The pointing block (ECSS indices, radopt.pointing) as a table, arcsec."""
    if not p:
        return
    ws = "/".join(f"{w:g}" for w in p["windows_s"])
    print(
        f"  pointing indices at {100 * p['level']:.4g} % ({p['interpretation']}), window "
        f"{p['window_s']} s, LOS = {p['los_axis']}; arcsec; RPE/RKE over {ws} s, PDE "
        f"{p['pde_window_s']:g} s windows {p['pde_separation_s']:g} s apart"
    )
    print(
        f"    {'axis':<6}{'RMS':>8}{'max':>8}{'APE':>8}{'RPE':>20}{'PDE':>8}"
        f"{'know RMS':>10}{'AKE':>8}{'RKE':>20}"
    )
    for name in ("los", "roll", "total"):
        a = p[name]
        rpe = "/".join(fmt(v, ".3g") for v in a["RPE_arcsec"].values())
        rke = "/".join(fmt(v, ".3g") for v in a["RKE_arcsec"].values())
        print(
            f"    {name:<6}{fmt(a['rms_arcsec'], '.3g'):>8}{fmt(a['max_arcsec'], '.3g'):>8}"
            f"{fmt(a['APE_arcsec'], '.3g'):>8}{rpe:>20}{fmt(a['PDE_arcsec'], '.3g'):>8}"
            f"{fmt(a['knowledge_rms_arcsec'], '.3g'):>10}{fmt(a['AKE_arcsec'], '.3g'):>8}"
            f"{rke:>20}"
        )


def print_campaign(rep: dict) -> None:
    print(
        f"{rep['runs']} runs: {rep['completed']} completed, {rep['failed']} failed; "
        f"table {rep['results']}"
    )
    for name in ("pointing_rms_arcsec", "knowledge_rms_arcsec", "peak_power_W"):
        st = rep["metrics"].get(name)
        if st and st["mean"] is not None:
            print(
                f"  {name:22s} mean {st['mean']:.4g}  p95 {st['p95']:.4g}  "
                f"p99.7 {st['p997']:.4g}  max {st['max']:.4g}"
            )
    for r in rep["requirements"]:
        v = "none" if r["value"] is None else f"{r['value']:.4g}"
        verdict = "PASSED" if r["passed"] else "FAILED"
        if "index" in r:
            w = "" if r["window_s"] is None else f"({r['window_s']:g} s)"
            print(
                f"  {r['axis']} {r['index']}{w} <= {r['max_arcsec']:g} arcsec at "
                f"{100 * r['level']:.4g} % ({r['interpretation']}): {v} {verdict}"
            )
            continue
        print(
            f"  {r['metric']} <= {r['max']:g} in {100 * r['quantile']:g} % of runs: {v} {verdict}"
        )
    pt = rep.get("pointing") or {}
    for name, by_level in pt.items():
        if name == "levels":
            continue
        for lv, vals in by_level.items():
            txt = ", ".join(f"{k} {fmt(v, '.3g')}" for k, v in vals.items())
            print(f"  {name} at {100 * float(lv):.4g} %: {txt} arcsec")
    if rep.get("runs_per_s"):
        print(f"  {rep['wall_s']:.1f} s wall, {rep['runs_per_s']:.3g} runs/s")
