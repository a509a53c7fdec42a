"""Plots of a closed-loop run: pointing, rates, dT, currents, power, Kn, solve time.

`plot_run` writes closed_loop.png (one run); `plot_compare` writes the controllers of one
scenario on one set of axes (compare_controllers.png).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.mpc.run_metrics import pointing_kind, rate_error_radps
from radopt.plotting.style import new_figure, save_figure
from radopt.pointing import index_samples
from radopt.units import ARCSEC_RAD

LOG_POWER_BELOW = 0.1
"""Power is drawn on a log axis when its peak is below this fraction of the limit (a linear
axis up to the limit would show it as a flat line at zero)."""


def _fmt(v, spec: str, scale: float = 1.0) -> str:
    """v * scale formatted with spec, or "n/a" for a figure the run does not have (None)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    return format(v * scale, spec)


def pointing_label(kind: str) -> str:
    """Axis label of the pointing figure for a summary's "pointing_kind"."""
    return {
        "attitude": "pointing error [arcsec]",
        "spin-axis": "spin-axis error [arcsec]",
    }.get(kind, "pointing / spin-axis error [arcsec]")


def log_positive(ax, t, v, *, floor_note: bool = True, **kw):
    """Plot v (>= 0) on a log y axis without clipping anything silently.

    Samples <= 0 (or non-finite) cannot be drawn on a log axis: they are left out and, with
    floor_note, counted in a note on the axis. Returns the plotted line.
    """
    v = np.asarray(v, dtype=float)
    ok = np.isfinite(v) & (v > 0)
    line = ax.plot(np.asarray(t)[: len(v)], np.where(ok, v, np.nan), **kw)[0]
    ax.set_yscale("log")
    n_out = int(np.sum(~ok))
    if floor_note and n_out:
        ax.text(
            0.99,
            0.02,
            f"{n_out} sample(s) <= 0 not drawn (log axis)",
            ha="right",
            va="bottom",
            fontsize=7,
            transform=ax.transAxes,
        )
    return line


def _summary_text(s: dict, est: dict | None) -> str:
    kind = s.get("pointing_kind", "attitude")
    what = "spin-axis error" if kind == "spin-axis" else "pointing"
    sw = s.get("steady_window_s") or [None, None]
    lines = [
        f"{s['steps']} steps of {_fmt(s.get('dt_s'), 'g')} s, status {s.get('status', 'ok')}",
        f"{what} over the hold window {_fmt(s['hold_window_s'][0], 'g')}-"
        f"{_fmt(s['hold_window_s'][1], 'g')} s:",
        f"  RMS {_fmt(s['pointing_rms_arcsec'], '.4g')} arcsec, "
        f"max {_fmt(s['pointing_max_arcsec'], '.4g')} arcsec",
        f"steady state ({_fmt(sw[0], 'g')}-{_fmt(sw[1], 'g')} s):",
        f"  RMS {_fmt(s.get('steady_pointing_rms_arcsec'), '.4g')} arcsec, "
        f"max {_fmt(s.get('steady_pointing_max_arcsec'), '.4g')} arcsec",
        f"rate error RMS {_fmt(s.get('rate_error_rms_radps'), '.3g')} rad/s, "
        f"steady {_fmt(s.get('steady_rate_error_rms_radps'), '.3g')} rad/s",
        f"fallbacks {s['fallbacks']} (steps)",
        f"controller step median {_fmt(s['solve_time_ms']['median'], '.3g')} ms",
        f"peak power {_fmt(s['peak_power_W'], '.3g', 1e3)} mW, "
        f"max |ΔT| {_fmt(s['max_abs_dT_K'], '.3g')} K",
    ]
    if est:
        lines.append(
            "knowledge RMS "
            + "/".join(_fmt(v, ".3g") for v in est["knowledge_rms_arcsec"])
            + " arcsec (x/y/z)"
        )
    return "\n".join(lines)


def plot_run(run, sc, out_dir: str | Path) -> list[Path]:
    """Write closed_loop.png (`run_figure`) and pointing.png (`pointing_figure`)."""
    paths = [save_figure(run_figure(run, sc), Path(out_dir) / "closed_loop.png")]
    if getattr(run, "pointing_errors", None) is not None and run.summary.get("pointing"):
        paths.append(save_figure(pointing_figure(run, sc), Path(out_dir) / "pointing.png"))
    return paths


def pointing_figure(run, sc):
    """Line-of-sight error (true and knowledge), its RPE over the middle window and the
    distribution of |LOS| against the APE at the stated level (pointing.png)."""

    p = run.summary["pointing"]

    t, err, tk, know = run.pointing_errors
    los_v = err.los / ARCSEC_RAD
    los_kv = None if know is None else know.los / ARCSEC_RAD
    los = np.linalg.norm(los_v, axis=1)
    los_k = None if los_kv is None else np.linalg.norm(los_kv, axis=1)
    lo, hi = p["window_s"]
    fig, axes = new_figure(1, 3, size=(15, 4))
    axes = list(np.ravel(axes))
    ax = axes[0]
    ax.plot(t, los, lw=0.8, label="pointing (true vs commanded)")
    if los_k is not None:
        ax.plot(tk, los_k, lw=0.6, alpha=0.7, label="knowledge (estimate vs true)")
    ax.axvspan(lo, hi, color="tab:green", alpha=0.08, label="scored window")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"line-of-sight error [arcsec] ({p['los_axis']})")
    ax.legend(fontsize=8)
    ax = axes[1]
    w = p["windows_s"][len(p["windows_s"]) // 2]
    m = (t >= lo) & (t <= hi)
    d = run.summary.get("dt_s", 1.0)
    rpe = index_samples("RPE", t[m], los_v[m], window_s=w, span=(lo, hi))
    ax.plot(np.arange(rpe.size) * d + lo, rpe, lw=0.8)
    ape_rpe = p["los"]["RPE_arcsec"].get(f"{w:g}")
    if ape_rpe is not None:
        ax.axhline(ape_rpe, color="r", ls="--", label=f"RPE({w:g} s) at {100 * p['level']:.4g} %")
        ax.legend(fontsize=8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"LOS RPE over {w:g} s windows [arcsec]")
    ax = axes[2]
    k_in = None if los_k is None else los_k[(tk >= lo) & (tk <= hi)]
    for series, label in ((los[m], "pointing"), (k_in, "knowledge")):
        if series is None or not len(series):
            continue
        v = np.sort(series)
        ax.plot(v, np.arange(1, v.size + 1) / v.size, label=label)
    if p["los"]["APE_arcsec"] is not None:
        ax.axvline(p["los"]["APE_arcsec"], color="r", ls="--", label="APE (pointing)")
    ax.axhline(p["level"], color="k", ls=":", lw=0.8)
    ax.set_xlabel("|LOS error| [arcsec]")
    ax.set_ylabel("fraction of samples (temporal)")
    ax.legend(fontsize=8)
    fig.suptitle(f"{sc.name} / {run.summary.get('controller')}: line of sight")
    return fig


def run_figure(run, sc):
    """The figure of closed_loop.png (a matplotlib Figure, not registered with pyplot).

    Titled with the scenario and controller; pointing (or, in a spin, the spin axis's
    direction error) and power on log axes where the numbers need it, nothing clipped without
    a note; a spin adds a rate-error panel.
    """

    s = run.summary
    est = run.knowledge_arcsec is not None
    kind = s.get("pointing_kind") or pointing_kind(sc)
    spin = kind != "attitude"
    n_panels = 7 + int(spin) + (2 if est else 0) + 1  # + the text box
    rows = (n_panels + 1) // 2
    fig, axes = new_figure(rows, 2, size=(12, 3.25 * rows))
    flat = list(axes.flat)
    t = run.t_s
    lo, hi = sc.hold_window_s
    sw = s.get("steady_window_s")

    def shade(ax, label: bool = False):
        ax.axvspan(lo, hi, color="tab:green", alpha=0.08, label="hold window" if label else None)
        if sw:
            ax.axvspan(
                sw[0], sw[1], color="tab:green", alpha=0.08, label="steady state" if label else None
            )

    ax = flat.pop(0)
    log_positive(ax, t, run.pointing_arcsec, label="true " + pointing_label(kind).split(" [")[0])
    shade(ax, label=True)
    if kind == "attitude":
        ax.axhline(0.1, color="r", ls=":", label="0.1 arcsec")
    ax.set_ylabel(pointing_label(kind))
    ax.legend(fontsize=8)
    ax = flat.pop(0)
    w = sc.model.layout.rate_radps(run.x)
    for i, lab in enumerate("xyz"):
        ax.plot(t, w[:, i], label=f"ω{lab}")
    ax.set_ylabel("body rate [rad/s]")
    ax.legend(fontsize=8)
    ax = flat.pop(0)
    ax.plot(t, run.dT_K, lw=0.7)
    ax.set_ylabel("pair ΔT [K]")
    ax = flat.pop(0)
    ax.step(t[:-1], run.u * 1e3, where="post", lw=0.7)
    ax.set_ylabel("pair TED current [mA]")
    ax = flat.pop(0)
    p_mW = np.asarray(run.power_W, dtype=float) * 1e3
    lim_mW = sc.nmpc.power_max_W * 1e3
    finite = p_mW[np.isfinite(p_mW)]
    peak = float(finite.max()) if finite.size else 0.0
    if 0 < peak < LOG_POWER_BELOW * lim_mW:
        log_positive(ax, t, p_mW, color="k")
        ax.set_ylabel("TED power [mW] (log)")
        ax.text(
            0.01,
            0.95,
            f"peak {peak:.3g} mW; limit {lim_mW:.3g} mW (off scale)",
            va="top",
            fontsize=8,
            transform=ax.transAxes,
        )
    else:
        ax.plot(t, p_mW, "k")
        ax.axhline(lim_mW, color="r", ls=":", label=f"limit {lim_mW:.3g} mW")
        ax.set_ylabel("TED power [mW]")
        ax.legend(fontsize=8)
    ax = flat.pop(0)
    ax.plot(t, run.knudsen.min(axis=1), "b", label="min")
    ax.plot(t, run.knudsen.max(axis=1), "r--", label="max")
    ax.set_ylabel("Knudsen number [-]")
    ax.legend(fontsize=8)
    ax = flat.pop(0)
    ax.plot(t[:-1], run.solve_ms, ".", ms=2)
    for f in run.fallback:
        ax.axvline(f["t_s"], color="r", lw=0.5)
    ax.set_ylabel("controller step time [ms]")
    if np.any(np.isfinite(run.solve_ms) & (np.asarray(run.solve_ms) > 0)):
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "n/a (no step time)", ha="center", transform=ax.transAxes)
    if spin:
        ax = flat.pop(0)
        log_positive(ax, t, rate_error_radps(sc, t, run.x), label="|ω - ω_ref|")
        shade(ax)
        ax.set_ylabel("rate error [rad/s]")
        ax.legend(fontsize=8)
    if est:
        ts = t[: len(run.knowledge_arcsec)]
        ax = flat.pop(0)
        colors = ("tab:blue", "tab:orange", "tab:green")
        for i, (lab, c) in enumerate(zip("xyz", colors, strict=True)):
            ax.plot(ts, run.knowledge_arcsec[:, i], color=c, lw=0.6, label=f"error {lab}")
            ax.plot(ts, 3 * run.filter_sigma_arcsec[:, i], color=c, ls="--", lw=0.6)
            ax.plot(ts, -3 * run.filter_sigma_arcsec[:, i], color=c, ls="--", lw=0.6)
        ax.set_ylabel("knowledge error [arcsec]\n(dashed: filter ±3σ)")
        ax.legend(fontsize=8, ncol=3)
        ax = flat.pop(0)
        log_positive(ax, t, run.pointing_arcsec, label=f"{kind} (true)")
        kn = np.linalg.norm(run.knowledge_arcsec, axis=1)
        log_positive(ax, ts, kn, floor_note=False, lw=0.6, label="knowledge |error|")
        shade(ax)
        ax.set_ylabel("pointing vs knowledge [arcsec]")
        ax.legend(fontsize=8)
        e = s.get("estimation") or {}
        if e:
            ax.set_title(
                f"{e['estimator']}: knowledge RMS "
                + "/".join(f"{v:.3g}" for v in e["knowledge_rms_arcsec"])
                + " arcsec, NEES "
                + ("n/a" if e["nees_mean"] is None else f"{e['nees_mean']:.2f}")
                + " (dimensionless)",
                fontsize=9,
            )
    ax = flat.pop(0)
    ax.axis("off")
    ax.text(
        0.0,
        0.95,
        _summary_text(s, s.get("estimation") if est else None),
        va="top",
        family="monospace",
        fontsize=9,
        transform=ax.transAxes,
    )
    for ax in flat:
        ax.axis("off")
    for ax in axes.flat:
        ax.set_xlabel("time [s]")
    est_name = sc.estimator.type if hasattr(sc, "estimator") else "truth"
    fig.suptitle(
        f"{s['scenario']}: controller {s['controller']}, estimator {est_name}",
        fontsize=12,
    )
    return fig


def plot_compare(runs: dict, sc, path: str | Path) -> Path:
    """Write `compare_figure` to path (compare_controllers.png); returns the path."""
    return save_figure(compare_figure(runs, sc), path)


def compare_figure(runs: dict, sc):
    """The controllers' pointing against time on one set of axes (one line per controller).

    runs: controller name -> RunOutput of the same scenario. Log axis, the hold and
    steady-state windows shaded; the legend gives each controller's RMS over both.
    """

    kind = pointing_kind(sc)
    fig, ax = new_figure(1, 1, size=(9.0, 5.0))
    lo, hi = sc.hold_window_s
    ax.axvspan(lo, hi, color="tab:green", alpha=0.08, label="hold window")
    sw = None
    for name, run in runs.items():
        s = run.summary
        sw = s.get("steady_window_s") or sw
        log_positive(
            ax,
            run.t_s,
            run.pointing_arcsec,
            floor_note=False,
            lw=0.9,
            label=f"{name}: RMS {_fmt(s['pointing_rms_arcsec'], '.3g')} arcsec, "
            f"steady {_fmt(s.get('steady_pointing_rms_arcsec'), '.3g')} arcsec",
        )
    if sw:
        ax.axvspan(sw[0], sw[1], color="tab:green", alpha=0.08, label="steady-state window")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(pointing_label(kind))
    ax.set_title(f"{sc.name}: controllers compared (estimator {sc.estimator.type})")
    ax.legend(fontsize=8)
    return fig
