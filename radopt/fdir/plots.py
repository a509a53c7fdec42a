"""fdir.png: for each pair the monitor decided on (or a fault was injected in), its tests
against their thresholds, with the fault's onset and the detection marked: above, the
single-reading statistics (the TED's normalised current and gain errors, each vane's |nu|);
below, each vane's windowed sum of nu^2 between the stuck and noisy thresholds."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.plotting.style import new_figure, save_figure

__all__ = ["plot_fdir"]

FLOOR = 1e-2
"""Smallest value drawn on the log axes (a dropped thermistor's statistics are 0)."""


def _marks(ax, j: int, faults, events) -> None:
    for f in faults:
        if f.pair == j:
            ax.axvline(f.t_s, color="r", lw=0.9, label=f"{f.kind} starts")
    for e in events:
        if e.get("pair") == j and e["event"] == "detected":
            ax.axvline(e["t_s"], color="g", lw=0.9, ls=":", label=f"detected: {e['test']}")


def plot_fdir(monitor, faults, out_dir: str | Path) -> Path | None:
    """fdir.png in out_dir; None when there is no monitor, or nothing was injected into or
    decided on a pair."""
    if monitor is None or not monitor.trace_t_s:
        return None
    n = monitor.n
    pairs = sorted(
        {f.pair for f in faults if f.pair is not None}
        | {e["pair"] for e in monitor.events if e.get("pair") is not None}
    )
    if not pairs:
        return None
    t = np.asarray(monitor.trace_t_s)
    ted, nu = np.asarray(monitor.trace_ted), np.asarray(monitor.trace_nu)
    var = np.asarray(monitor.trace_var)
    th = monitor.th
    fig, axes = new_figure(2 * len(pairs), 1, size=(7.5, 3.6 * len(pairs)), sharex=True)
    axes = np.asarray(axes).ravel()
    for k, j in enumerate(pairs):
        top, low = axes[2 * k], axes[2 * k + 1]
        top.semilogy(t, np.maximum(ted[:, j], FLOOR), lw=1.2, label="TED current / gain error")
        top.semilogy(t, np.maximum(nu[:, j], FLOOR), lw=0.5, alpha=0.6, label="|nu| vane a")
        top.semilogy(t, np.maximum(nu[:, j + n], FLOOR), lw=0.5, alpha=0.6, label="|nu| vane b")
        top.axhline(th["normalised_innovation"], color="k", ls="--", lw=0.8, label="threshold")
        top.set_ylabel(f"pair {j}\nsigmas", fontsize=8)
        low.semilogy(t, np.maximum(var[:, j], FLOOR), lw=1.0, label="window sum nu^2, vane a")
        low.semilogy(t, np.maximum(var[:, j + n], FLOOR), lw=1.0, label="vane b")
        for key, what in (("variance_high", "noisy"), ("variance_low", "stuck")):
            low.axhline(th[key], color="k", ls="--", lw=0.8)
            low.annotate(what, (t[0], th[key]), fontsize=7, va="bottom")
        low.set_ylabel(f"pair {j}\nsum nu^2", fontsize=8)
        for ax in (top, low):
            _marks(ax, j, faults, monitor.events)
            ax.legend(fontsize=6, loc="lower left", ncol=3, framealpha=0.5)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(
        f"fault monitor: tests against thresholds for a false-alarm probability of "
        f"{monitor.settings.false_alarm_probability:g} per reading",
        fontsize=9,
    )
    fig.subplots_adjust(top=0.9, hspace=0.15)
    return save_figure(fig, Path(out_dir) / "fdir.png")
