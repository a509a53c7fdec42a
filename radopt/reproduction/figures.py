"""Paper figures 7, 9, 10, 11 and a force-per-kelvin vs fill pressure map with Kn regimes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.physics.design import PairDesign
from radopt.physics.gas import GAS_NAMES, get_gas
from radopt.physics.knudsen import PAPER_BOUNDS
from radopt.physics.mean_free_path import mean_free_path_m, pressure_for_mean_free_path_Pa
from radopt.plotting.style import GAS_COLOURS, new_figure, save_figure
from radopt.reproduction.table1 import PAIRS_PER_ACTUATOR, reproduce_table1


def fig_mean_free_path(out: Path, T_K: float) -> Path:
    """Mean free path vs pressure for He, Ar, N2 (paper Fig. 7)."""
    fig, ax = new_figure()
    p = np.logspace(-1, 3, 300)
    for name in GAS_NAMES:
        gas = get_gas(name)
        ax.loglog(p, 1e3 * mean_free_path_m(gas, T_K, p), color=GAS_COLOURS[name], label=name)
        ax.plot(gas.paper_pressure_Pa, 1.0, "o", color=GAS_COLOURS[name])
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="gap d = 1 mm")
    ax.set_xlabel("gas pressure p [Pa]")
    ax.set_ylabel("mean free path λ [mm]")
    ax.set_title(f"Mean free path vs pressure, T = {T_K:g} K (paper Fig. 7)")
    ax.legend()
    return save_figure(fig, out / "fig07_mean_free_path_vs_pressure.png")


def _pairs(T_K: float) -> dict[str, PairDesign]:
    return {n: PairDesign(get_gas(n), get_gas(n).paper_pressure_Pa, T_gas_K=T_K) for n in GAS_NAMES}


def fig_normal_and_shear(out: Path, T_K: float, dT_max_K: float) -> list[Path]:
    """Normal (Fig. 9) and corrected shear (Fig. 10) force of one pair vs temperature difference."""
    dT = np.linspace(0.0, dT_max_K, 101)
    paths = []
    for kind, fname, title in (
        ("normal", "fig09_normal_force_vs_dT.png", "Normal force, one pair (paper Fig. 9)"),
        ("shear", "fig10_shear_force_vs_dT.png", "Corrected shear force, one pair (Fig. 10)"),
    ):
        fig, ax = new_figure()
        for name, pair in _pairs(T_K).items():
            f = pair.normal_force_N(dT) if kind == "normal" else pair.shear_force_N(dT)
            ax.plot(dT, 1e6 * f, color=GAS_COLOURS[name], label=name)
        ax.set_xlabel("pair temperature difference ΔT [K]")
        ax.set_ylabel("force [µN]")
        ax.set_title(title)
        ax.legend()
        paths.append(save_figure(fig, out / fname))
    return paths


def fig_actuator_force(out: Path, T_K: float) -> Path:
    """Net actuator force of 4 pairs vs dT with the design force marked (paper Fig. 11)."""
    tab = reproduce_table1(T_K)
    dT = np.linspace(0.0, 0.08, 161)
    fig, ax = new_figure()
    for name, pair in _pairs(T_K).items():
        ax.plot(
            dT, 1e6 * PAIRS_PER_ACTUATOR * pair.force_N(dT), color=GAS_COLOURS[name], label=name
        )
    for row in tab.rows:
        c = GAS_COLOURS[row.gas]
        ax.plot(row.dT_for_design_force_K, 1e6 * tab.design_force_N, "o", color=c)
        ax.plot(row.paper_dT_K, 1e6 * row.paper_dT_implied_actuator_force_N, "x", color=c, ms=8)
    ax.axhline(
        1e6 * tab.design_force_N,
        color="k",
        ls="--",
        lw=0.8,
        label="design force 4.2e-7 N (2.1e-8 N m / 5 cm)",
    )
    ax.plot([], [], "ko", label="dT for design force (this model)")
    ax.plot([], [], "kx", label="paper Table 1 dT")
    ax.set_xlabel("pair temperature difference ΔT [K]")
    ax.set_ylabel(f"actuator force, {PAIRS_PER_ACTUATOR} pairs [µN]")
    ax.set_title("Net actuator force vs ΔT (paper Fig. 11)")
    ax.legend(fontsize=8)
    return save_figure(fig, out / "fig11_actuator_force_vs_dT.png")


def fig_force_vs_pressure(out: Path, T_K: float, gap_m: float = 1e-3) -> Path:
    """Force per kelvin of one pair vs fill pressure, Knudsen regimes shaded (not in the paper)."""
    fig, ax = new_figure()
    bounds = PAPER_BOUNDS
    p_lo, p_hi = 1e-1, 1e5
    p = np.logspace(np.log10(p_lo), np.log10(p_hi), 400)
    for name in GAS_NAMES:
        gas = get_gas(name)
        lam = mean_free_path_m(gas, T_K, p)
        # Keep only pressures where the effective vane width stays positive (eqs. 9-10).
        ok = 0.03 - 0.5 * lam * (2 - gas.alpha) / gas.alpha > 0
        f = np.full_like(p, np.nan)
        for i in np.flatnonzero(ok):
            f[i] = PairDesign(gas, p[i], T_gas_K=T_K, gap_m=gap_m).force_per_K_N
        ax.loglog(p, f, color=GAS_COLOURS[name], label=name)
        pd = PairDesign(gas, gas.paper_pressure_Pa, T_gas_K=T_K, gap_m=gap_m)
        ax.plot(
            pd.pressure_Pa,
            pd.force_per_K_N,
            "*",
            ms=12,
            color=GAS_COLOURS[name],
            markeredgecolor="k",
        )
    he = get_gas("He")
    p_fm = pressure_for_mean_free_path_Pa(he, T_K, bounds.kn_high * gap_m)
    p_cs = pressure_for_mean_free_path_Pa(he, T_K, bounds.kn_low * gap_m)
    ax.axvspan(p_lo, p_fm, color="tab:red", alpha=0.08)
    ax.axvspan(p_fm, p_cs, color="tab:green", alpha=0.08)
    ax.axvspan(p_cs, p_hi, color="tab:purple", alpha=0.08)
    ymin = ax.get_ylim()[0]
    for x, txt in (
        (np.sqrt(p_lo * p_fm), "free\nmolecular"),
        (np.sqrt(p_fm * p_cs), "transitional\n(model valid)"),
        (np.sqrt(p_cs * p_hi), "continuum/\nslip"),
    ):
        ax.text(x, ymin * 3, txt, ha="center", va="bottom", fontsize=8)
    ax.plot([], [], "k*", label="paper design point (Kn = 1)")
    ax.set_xlabel("fill pressure p [Pa]")
    ax.set_ylabel("force per kelvin, one pair [N/K]")
    ax.set_title(
        f"Force per kelvin vs pressure, gap {1e3 * gap_m:g} mm, T = {T_K:g} K\n"
        "(regime bands drawn for He; model extrapolated outside transitional)"
    )
    ax.legend(fontsize=8)
    return save_figure(fig, out / "force_per_K_vs_pressure.png")


def write_paper_figures(out_dir: str | Path, T_K: float = 293.15) -> list[Path]:
    """Write all reproduction figures as PNG into out_dir; return their paths."""
    out = Path(out_dir)
    paths = [fig_mean_free_path(out, T_K)]
    paths += fig_normal_and_shear(out, T_K, dT_max_K=2.0)
    paths.append(fig_actuator_force(out, T_K))
    paths.append(fig_force_vs_pressure(out, T_K))
    return paths
