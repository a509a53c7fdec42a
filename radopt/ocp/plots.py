"""Plots of an optimised manoeuvre: plan (nodes) against its re-simulation on the plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.dynamics.quaternion import attitude_error_small_rad
from radopt.plotting.style import new_figure, save_figure

ARCSEC_PER_RAD = 180 / np.pi * 3600


def plot_ocp(p, res, traj, out_dir: str | Path) -> list[Path]:
    """Write ocp.png: attitude error, rates, dT, currents, power and Kn (thermal)."""
    thermal = p.model.actuator == "thermal"
    lay = p.model.layout
    rows = 3 if thermal else 2
    fig, axes = new_figure(rows, 2, size=(12, 3.3 * rows))
    t, tr = res.t_s, traj.t_s
    ax = axes[0, 0]
    if p.maneuver == "slew":
        e_plan = attitude_error_small_rad(lay.quaternion(res.x), p.q_target) * ARCSEC_PER_RAD
        e_sim = attitude_error_small_rad(lay.quaternion(traj.x), p.q_target) * ARCSEC_PER_RAD
        ax.semilogy(tr, np.maximum(e_sim, 1e-4), label="re-simulated")
        ax.semilogy(t, np.maximum(e_plan, 1e-4), "o", ms=3, label="plan nodes")
        ax.axhline(5.0, color="r", ls=":", label="5 arcsec")
        ax.set_ylabel("attitude error to target [arcsec]")
    else:
        rpm_sim = np.linalg.norm(lay.rate_radps(traj.x), axis=1) * 60 / (2 * np.pi)
        ax.plot(tr, rpm_sim, label="re-simulated")
        ax.plot(
            t,
            np.linalg.norm(lay.rate_radps(res.x), axis=1) * 60 / (2 * np.pi),
            "o",
            ms=3,
            label="plan nodes",
        )
        ax.axhline(
            np.linalg.norm(p.w_target_radps) * 60 / (2 * np.pi), color="r", ls=":", label="target"
        )
        ax.set_ylabel("spin rate [RPM]")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for i, lab in enumerate("xyz"):
        ax.plot(tr, traj.x[:, 4 + i], label=f"ω{lab}")
    ax.set_ylabel("body rate [rad/s]")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    tq = traj.outputs["torque_Nm"] if thermal else np.repeat(res.u, p.grid.resim_substeps, axis=0)
    tt = tr if thermal else tr[:-1]
    for i, lab in enumerate("xyz"):
        ax.plot(tt, tq[:, i] * 1e6, label=f"τ{lab}")
    ax.set_ylabel("actuator torque [µN m]")
    ax.legend(fontsize=8)
    if thermal:
        ax = axes[1, 1]
        ax.step(t[:-1], res.u * 1e3, where="post", lw=0.8)
        ax.axhline(p.limits.current_max_A * 1e3, color="r", ls=":")
        ax.axhline(-p.limits.current_max_A * 1e3, color="r", ls=":")
        ax.set_ylabel("pair TED current [mA]")
        ax = axes[2, 0]
        ax.plot(tr, traj.outputs["dT_K"], lw=0.8)
        ax.axhline(p.limits.dT_max_K, color="r", ls=":")
        ax.axhline(-p.limits.dT_max_K, color="r", ls=":")
        ax.set_ylabel("pair ΔT [K]")
        ax = axes[2, 1]
        ax.plot(tr, traj.outputs["power_W"][:, 0] * 1e3, "k")
        ax.axhline(p.limits.power_max_W * 1e3, color="r", ls=":", label="limit")
        ax.set_ylabel("TED power [mW]")
        ax2 = ax.twinx()
        ax2.plot(tr, traj.outputs["knudsen"].max(axis=1), "b--", lw=0.8)
        ax2.set_ylabel("max Kn", color="b")
    else:
        axes[1, 1].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{p.name}: {p.objective}, T = {res.final_time_s:.1f} s ({res.status})")
    return [save_figure(fig, Path(out_dir) / "ocp.png")]
