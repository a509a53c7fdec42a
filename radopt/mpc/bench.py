"""Step-time comparison of the controllers on the hold scenario's NLP, in one run."""

from __future__ import annotations

import dataclasses

import numpy as np

from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import MpcScenario


def bench_mpc(
    sc: MpcScenario, steps: int = 40, ipopt_steps: int = 15, progress: bool = False
) -> dict:
    """Median step times (ms) of full NMPC (RTI), IPOPT on the same NLP, torque MPC + allocator.

    Each controller flies the first `steps` seconds of the scenario closed loop (IPOPT fewer,
    it is slow); the first step (set-up, JIT) is left out of the medians.
    """
    out = {}
    runs = {
        "full_nmpc": ("full", steps),
        "ipopt": ("full-ipopt", ipopt_steps),
        "torque_mpc": ("torque", steps),
        "pd": ("pd", steps),
    }
    for key, (ctrl, k) in runs.items():
        short = dataclasses.replace(sc, duration_s=k * sc.dt_s, hold_window_s=(0.0, k * sc.dt_s))
        r = run_closed_loop(short, ctrl, progress=progress)
        t = r.solve_ms[1:]
        out[f"{key}_median_ms"] = float(np.median(t[np.isfinite(t)]))
        out[f"{key}_steps"] = int(len(t))
        out[f"{key}_fallbacks"] = r.summary["fallbacks"]
    out["ipopt_over_full_nmpc"] = out["ipopt_median_ms"] / out["full_nmpc_median_ms"]
    out["full_nmpc_over_torque_mpc"] = out["full_nmpc_median_ms"] / out["torque_mpc_median_ms"]
    return out
