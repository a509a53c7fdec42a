"""The trade-off figures of docs/pointing.md: LOS pointing against control bandwidth and
against the control filter's process noise (`python docs/make_pointing_figures.py`).

Flies hold_srp (600 s, shipped sensors, mismatched plant) with the PD controller at several
natural frequencies, and the torque MPC and PD at several control-filter q_w; writes
docs/pointing/tradeoff.json (every run's LOS indices) and docs/pointing/tradeoff.png. About
two minutes on one core; `--plot-only` redraws the figure from the JSON.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

OUT = Path(__file__).with_name("pointing")
WN_RADPS = (0.03, 0.05, 0.08, 0.12, 0.15, 0.2, 0.3)
Q_W = (1e-7, 3e-7, 1e-6, 3e-6, 1e-5)
DURATION_S = 600.0


def _los(summary: dict) -> dict:
    a = summary["pointing"]["los"]
    return {
        "rms_arcsec": a["rms_arcsec"],
        "APE_arcsec": a["APE_arcsec"],
        "RPE10_arcsec": a["RPE_arcsec"]["10"],
        "knowledge_rms_arcsec": a["knowledge_rms_arcsec"],
        "fallbacks": summary["fallbacks"],
    }


def main() -> int:
    if "--plot-only" in sys.argv:  # redraw from docs/pointing/tradeoff.json
        plot(json.loads((OUT / "tradeoff.json").read_text()))
        return 0
    import radopt
    from radopt.mpc.runner import run_closed_loop

    base = radopt.load_scenario(radopt.resolve_problem("hold_srp"), duration_s=DURATION_S)
    rows: dict = {"scenario": "hold_srp", "duration_s": DURATION_S, "pd_wn": [], "q_w": []}
    for wn in WN_RADPS:
        sc = dataclasses.replace(base, pd=dataclasses.replace(base.pd, wn_radps=wn))
        rows["pd_wn"].append(
            {"wn_radps": wn, **_los(run_closed_loop(sc, "pd", progress=False).summary)}
        )
        print("pd wn", wn, rows["pd_wn"][-1], flush=True)
    for q in Q_W:
        cf = dataclasses.replace(base.control_filter, rate_noise_radps_per_sqrt_s=q)
        sc = dataclasses.replace(base, control_filter=cf)
        for c in ("torque", "pd"):
            r = _los(run_closed_loop(sc, c, progress=False).summary)
            rows["q_w"].append({"q_w": q, "controller": c, **r})
            print("q_w", q, c, r, flush=True)
    off = dataclasses.replace(
        base, control_filter=dataclasses.replace(base.control_filter, enabled=False)
    )
    rows["no_control_filter"] = {
        c: _los(run_closed_loop(off, c, progress=False).summary) for c in ("torque", "pd")
    }
    OUT.mkdir(exist_ok=True)
    (OUT / "tradeoff.json").write_text(json.dumps(rows, indent=1) + "\n")
    plot(rows)
    return 0


def plot(rows: dict) -> None:
    """docs/pointing/tradeoff.png from the sweep's rows."""
    from matplotlib.ticker import NullFormatter

    from radopt.plotting.style import new_figure, save_figure

    fig, axes = new_figure(1, 2, size=(11, 4.2))
    a1, a2 = list(axes.ravel())
    wn = [r["wn_radps"] for r in rows["pd_wn"]]
    for k, lab in (("rms_arcsec", "LOS pointing RMS"), ("RPE10_arcsec", "LOS RPE(10 s), 99.73 %")):
        a1.plot(wn, [r[k] for r in rows["pd_wn"]], "o-", label=lab)
    a1.axhline(
        rows["pd_wn"][0]["knowledge_rms_arcsec"], color="k", ls="--", label="LOS knowledge RMS"
    )
    a1.set_xscale("log")
    a1.set_xticks(wn, [f"{w:g}" for w in wn])
    a1.xaxis.set_minor_formatter(NullFormatter())
    a1.set_xlabel("PD natural frequency wn [rad/s] (control bandwidth)")
    a1.set_ylabel("arcsec")
    a1.set_title("PD on hold_srp: bandwidth against noise and disturbance")
    a1.legend(fontsize=8)
    for c in ("torque", "pd"):
        pts = [r for r in rows["q_w"] if r["controller"] == c]
        a2.plot(
            [r["q_w"] for r in pts], [r["rms_arcsec"] for r in pts], "o-", label=f"{c}: LOS RMS"
        )
        a2.axhline(
            rows["no_control_filter"][c]["rms_arcsec"],
            ls=":",
            color="C0" if c == "torque" else "C1",
            label=f"{c} without the control filter",
        )
    a2.axhline(
        rows["q_w"][0]["knowledge_rms_arcsec"], color="k", ls="--", label="LOS knowledge RMS"
    )
    a2.set_xscale("log")
    a2.set_yscale("log")
    a2.set_xlabel("control filter q_w [rad/s^1.5] (how fast it follows the MEKF)")
    a2.set_ylabel("LOS pointing RMS [arcsec]")
    a2.set_title("what the controllers are shown")
    a2.legend(fontsize=8)
    save_figure(fig, OUT / "tradeoff.png")
    print(f"wrote {OUT / 'tradeoff.json'} and {OUT / 'tradeoff.png'}")


if __name__ == "__main__":
    sys.exit(main())
