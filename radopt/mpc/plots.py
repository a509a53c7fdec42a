"""Plots of a closed-loop run: pointing, rates, dT, currents, power, Kn, solve time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.plotting.style import new_figure, save_figure


def plot_run(run, sc, out_dir: str | Path) -> list[Path]:
    """Write closed_loop.png; returns the paths written."""
    fig, axes = new_figure(4, 2, size=(12, 13))
    t = run.t_s
    lo, hi = sc.hold_window_s
    ax = axes[0, 0]
    ax.semilogy(t, np.maximum(run.pointing_arcsec, 1e-5))
    ax.axvspan(lo, hi, color="tab:green", alpha=0.08, label="hold window")
    ax.axhline(0.1, color="r", ls=":", label="0.1 arcsec")
    ax.set_ylabel("pointing error [arcsec]")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for i, lab in enumerate("xyz"):
        ax.plot(t, run.x[:, 4 + i], label=f"ω{lab}")
    ax.set_ylabel("body rate [rad/s]")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(t, run.dT_K, lw=0.7)
    ax.set_ylabel("pair ΔT [K]")
    ax = axes[1, 1]
    ax.step(t[:-1], run.u * 1e3, where="post", lw=0.7)
    ax.set_ylabel("pair TED current [mA]")
    ax = axes[2, 0]
    ax.plot(t, run.power_W * 1e3, "k")
    ax.axhline(sc.nmpc.power_max_W * 1e3, color="r", ls=":", label="limit")
    ax.set_ylabel("TED power [mW]")
    ax.legend(fontsize=8)
    ax = axes[2, 1]
    ax.plot(t, run.knudsen.min(axis=1), "b", label="min")
    ax.plot(t, run.knudsen.max(axis=1), "r--", label="max")
    ax.set_ylabel("Knudsen number")
    ax.legend(fontsize=8)
    ax = axes[3, 0]
    ax.plot(t[:-1], run.solve_ms, ".", ms=2)
    for f in run.fallback:
        ax.axvline(f["t_s"], color="r", lw=0.5)
    ax.set_ylabel("controller step time [ms]")
    ax.set_yscale("log")
    axes[3, 1].axis("off")
    s = run.summary
    axes[3, 1].text(
        0.0,
        0.9,
        "\n".join(
            [
                f"scenario {s['scenario']}, controller {s['controller']}",
                f"pointing RMS {s['pointing_rms_arcsec']:.4g} arcsec, "
                f"max {s['pointing_max_arcsec']:.4g}",
                f"fallbacks {s['fallbacks']}",
                f"step time median {s['solve_time_ms']['median']:.3g} ms",
                f"peak power {1e3 * s['peak_power_W']:.3g} mW, max |ΔT| {s['max_abs_dT_K']:.3g} K",
            ]
        ),
        va="top",
        family="monospace",
        fontsize=9,
        transform=axes[3, 1].transAxes,
    )
    for ax in axes[3]:
        ax.set_xlabel("time [s]")
    return [save_figure(fig, Path(out_dir) / "closed_loop.png")]
