"""Write the tutorial notebooks from cell sources (run: python notebooks/make_notebooks.py)."""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).parent


def write(name: str, cells: list) -> None:
    """Write one notebook with the given cells, without outputs."""
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, HERE / name)


def paper_reproduction() -> None:
    """notebooks/01_paper_reproduction.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    write(
        "01_paper_reproduction.ipynb",
        [
            md(
                "# 01 — Reproducing Nallapu et al. (2017)\n\n"
                "Table 1 and Figs. 7, 9-11 of *Radiometric Actuators for Spacecraft Attitude "
                "Control*, recomputed with `radopt.physics`. See `docs/physics.md` for the "
                "equations and errata."
            ),
            code(
                "import numpy as np\nimport matplotlib.pyplot as plt\n"
                "from radopt.physics import PairDesign, get_gas, mean_free_path_m\n"
                "from radopt.reproduction import reproduce_table1"
            ),
            md("## Table 1 side by side"),
            code(
                "tab = reproduce_table1(293.15)\n"
                "for r in tab.rows:\n"
                '    print(f"{r.gas}: p(λ=1 mm) = {r.pressure_for_lambda_1mm_Pa:.3f} Pa "\n'
                '          f"(paper {r.paper_pressure_Pa}), F/K = {r.force_per_K_per_pair_N:.3e} N/K, "\n'
                '          f"dT design = {r.dT_for_design_force_K:.4f} K (paper {r.paper_dT_K})")\n'
                "for n in tab.notes:\n    print('-', n)"
            ),
            code(
                "# The pressure column is reproduced within 1 %\n"
                "assert all(abs(r.pressure_rel_diff) < 0.01 for r in tab.rows)"
            ),
            md("## Mean free path vs pressure (Fig. 7)"),
            code(
                "p = np.logspace(-1, 3, 200)\nfig, ax = plt.subplots()\n"
                "for g in ('He', 'Ar', 'N2'):\n"
                "    ax.loglog(p, 1e3 * mean_free_path_m(get_gas(g), 293.15, p), label=g)\n"
                "ax.axhline(1.0, ls='--', c='k'); ax.set_xlabel('p [Pa]'); ax.set_ylabel('λ [mm]')\n"
                "ax.legend(); plt.show()"
            ),
            md("## Net actuator force vs ΔT (Fig. 11)"),
            code(
                "dT = np.linspace(0, 0.08, 50)\nfig, ax = plt.subplots()\n"
                "for g in ('He', 'Ar', 'N2'):\n"
                "    gas = get_gas(g)\n"
                "    pair = PairDesign(gas, gas.paper_pressure_Pa)\n"
                "    ax.plot(dT, 4e6 * pair.force_N(dT), label=g)\n"
                "ax.axhline(0.42, ls='--', c='k', label='4.2e-7 N design force')\n"
                "ax.set_xlabel('ΔT [K]'); ax.set_ylabel('force of 4 pairs [µN]'); ax.legend(); plt.show()"
            ),
            md(
                "## Presets compared\n\nThe paper's argon diameter (348 pm) against the kinetic "
                "one (340 pm), and the VHS preset whose diameter shrinks with temperature."
            ),
            code(
                "for preset in ('paper', 'kinetic', 'vhs'):\n"
                "    gas = get_gas('Ar', preset)\n"
                "    pd = PairDesign(gas, 7.56)\n"
                '    print(f"Ar/{preset:8s} d = {1e12 * gas.diameter_m(293.15):.1f} pm, "\n'
                '          f"Kn = {pd.knudsen:.3f}, F/K = {pd.force_per_K_N:.3e} N/K")'
            ),
        ],
    )


if __name__ == "__main__":
    paper_reproduction()
