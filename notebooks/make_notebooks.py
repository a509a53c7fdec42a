"""Write the tutorial notebooks from cell sources, and with --execute run them and store the
outputs (so they show where the repository is browsed).

    python notebooks/make_notebooks.py             # write the cells (outputs dropped)
    python notebooks/make_notebooks.py --execute   # ... and execute, saving outputs
    python notebooks/make_notebooks.py --execute 04_closed_loop_mpc.ipynb   # just one

Every notebook is one entry of NOTEBOOKS: a file name and a function returning its cells. To
add one, write `def my_topic() -> list:` returning markdown and code cells (the first a
markdown title; end with an assert cell on the key numbers, which tests/test_notebooks.py runs)
and add `NotebookSpec("06_my_topic.ipynb", my_topic)` to NOTEBOOKS in its place. The generator
puts a setup cell after the title: `OUT`, the notebook's own folder under results/ (ignored by
git; every file a notebook writes goes there), and inline figures as PNG at a modest dpi.
Executed from notebooks/ (as Jupyter does), results land in notebooks/results/.
"""

import argparse
import base64
import io
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).parent
FIGURE_DPI = 72
"""dpi of the inline matplotlib figures (the stored files stay small)."""
IMAGE_MAX_WIDTH_PX = 800
"""Stored PNG outputs wider than this (the library's own figures, 150 dpi) are scaled down."""
TIMEOUT_S = 1800


@dataclass(frozen=True)
class NotebookSpec:
    """One notebook: its file name in notebooks/ and the function that returns its cells."""

    name: str
    cells: Callable[[], list]

    @property
    def stem(self) -> str:
        return Path(self.name).stem


def setup_cell(spec: NotebookSpec):
    """The cell the generator puts after every title: the output folder and figure format."""
    return new_code_cell(
        "# Setup (written by make_notebooks.py): outputs go to OUT under results/ (ignored by\n"
        "# git), inline figures are small PNGs\n"
        "from pathlib import Path\n"
        "import matplotlib.pyplot as plt\n"
        "%matplotlib inline\n"
        "%config InlineBackend.figure_formats = ['png']\n"
        f"plt.rcParams['figure.dpi'] = {FIGURE_DPI}\n"
        f"OUT = Path('results') / '{spec.stem}'\n"
        "OUT.mkdir(parents=True, exist_ok=True)"
    )


def build(spec: NotebookSpec):
    """The notebook of spec, without outputs: title, setup cell, then its own cells."""
    cells = spec.cells()
    nb = new_notebook(cells=[cells[0], setup_cell(spec), *cells[1:]])
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.metadata["language_info"] = {"name": "python"}
    return nb


def shrink_images(nb, max_width: int = IMAGE_MAX_WIDTH_PX) -> None:
    """Store PNG outputs small (in place): at most max_width pixels wide, 256 colours."""
    from PIL import Image

    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" not in data:
                continue
            raw = base64.b64decode(data["image/png"])
            img = Image.open(io.BytesIO(raw))
            if img.mode == "P":  # already shrunk
                continue
            img = img.convert("RGB")
            if img.width > max_width:
                h = round(img.height * max_width / img.width)
                img = img.resize((max_width, h), Image.LANCZOS)
            buf = io.BytesIO()
            img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(
                buf, "PNG", optimize=True
            )
            if buf.tell() < len(raw):
                data["image/png"] = base64.b64encode(buf.getvalue()).decode("ascii")
                out.setdefault("metadata", {}).pop("image/png", None)


def execute(nb, cwd: Path = HERE):
    """Run nb top to bottom in cwd (nbclient, the python3 kernel) and keep its outputs."""
    from nbclient import NotebookClient

    env_backend = os.environ.pop("MPLBACKEND", None)  # the kernel's inline backend draws
    try:
        NotebookClient(
            nb,
            timeout=TIMEOUT_S,
            kernel_name="python3",
            record_timing=False,
            resources={"metadata": {"path": str(cwd)}},
        ).execute()
    finally:
        if env_backend is not None:
            os.environ["MPLBACKEND"] = env_backend
    shrink_images(nb)
    return nb


def write(spec: NotebookSpec, run: bool = False) -> Path:
    """Write notebooks/<spec.name>; with run, executed (outputs stored)."""
    nb = build(spec)
    if run:
        execute(nb)
    path = HERE / spec.name
    nbformat.write(nb, path)
    return path


def paper_reproduction() -> list:
    """Cells of notebooks/01_paper_reproduction.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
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
        code(
            "# Key numbers (docs/physics.md, erratum 3): the dT that gives the text's 4.2e-7 N\n"
            "# design force from four pairs\n"
            "dT_design = {r.gas: r.dT_for_design_force_K for r in tab.rows}\n"
            "for g, v in {'He': 0.0101, 'Ar': 0.0224, 'N2': 0.0237}.items():\n"
            "    assert abs(dT_design[g] / v - 1) < 0.01, (g, dT_design[g])"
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
    ]


def allocation() -> list:
    """Cells of notebooks/02_allocation.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 02 — Control allocation over the 24 vane pairs\n\n"
            "Geometry of the default 3U CubeSat, its attainable torque set with and without the "
            "power limit and a lost face, and the allocation methods compared."
        ),
        code(
            "import numpy as np\nimport matplotlib.pyplot as plt\nfrom IPython.display import Image, display\n"
            "from radopt.spacecraft.loader import load_spacecraft\n"
            "from radopt.spacecraft.geometry import geometry_report\n"
            "from radopt.allocation import (problem_from_spacecraft, attainable_set, make_allocator,\n"
            "                               available_methods, controllability)\n"
            "from radopt.allocation.compare import compare_allocators\n"
            "from radopt.allocation.plots import plot_geometry, plot_attainable, plot_comparison\n"
            "sc = load_spacecraft()\nrep = geometry_report(sc)\n"
            "print('singular values [N m/K]:', rep.singular_values)\n"
            "print('pure-axis authority [N m]:', rep.axis_authority_Nm)"
        ),
        code("display(Image(filename=str(plot_geometry(sc, OUT / 'geometry.png'))))"),
        md(
            "## Attainable torque set\n\nBox limits give a zonotope; the power limit and failures shrink it."
        ),
        code(
            "prob = problem_from_spacecraft(sc)\n"
            "plusx = [i for i, f in enumerate(sc.faces()) if f == '+x']\n"
            "sets = [attainable_set(prob, power=False, label='box'),\n"
            "        attainable_set(prob, power=True, label=f'box + {prob.power_max_W} W'),\n"
            "        attainable_set(prob.with_failed(plusx), power=True, label='+x face lost')]\n"
            "for s in sets:\n    print(f'{s.label:16s} volume {s.volume_Nm3:.3e} N^3 m^3, axis authority {s.axis_authority_Nm}')\n"
            "display(Image(filename=str(plot_attainable(sets, OUT / 'attainable.png'))))"
        ),
        code(
            "# Key numbers (docs/allocation.md): pure-axis authority ~2e-5 N m about x and y,\n"
            "# ~1e-5 N m about z; the power limit and a lost face shrink the set\n"
            "assert np.allclose(rep.axis_authority_Nm, [2.03e-5, 2.03e-5, 1.04e-5], rtol=0.01)\n"
            "assert sets[2].volume_Nm3 < sets[1].volume_Nm3 < sets[0].volume_Nm3"
        ),
        md("## One allocation, every method"),
        code(
            "tau = np.array([4e-6, -3e-6, 2e-6])\n"
            "results = {}\n"
            "for m in available_methods():\n"
            "    r = results[m] = make_allocator(prob, m).solve(tau)\n"
            "    print(f'{m:16s} {r.status.value:10s} err {r.torque_error_Nm:.2e} N m  power {r.power_W:.4f} W')"
        ),
        code(
            "# tau is attainable: every method meets it to ~1e-6 |tau| (the regularisation),\n"
            "# within the power limit\n"
            "for m, r in results.items():\n"
            "    assert r.ok and r.torque_error_Nm < 1e-5 * np.linalg.norm(tau), m\n"
            "    assert r.power_W <= prob.power_max_W * (1 + 1e-9), m"
        ),
        md("## Solver comparison"),
        code(
            "cmp = compare_allocators(prob, n=40, progress=False)\n"
            "print(f\"{'method':16s}{'median us':>10s}{'p99 us':>10s}{'rel err':>10s}\")\n"
            "for m in cmp.methods:\n"
            "    print(f'{m.name:16s}{m.median_us:10.1f}{m.p99_us:10.1f}{m.max_rel_torque_error:10.1e}')\n"
            "display(Image(filename=str(plot_comparison(cmp, OUT / 'compare.png'))))"
        ),
    ]


def slew_and_spinup() -> list:
    """Cells of notebooks/03_slew_and_spinup.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 03 — Slews and spin-ups by trajectory optimisation\n\n"
            "Minimum-time manoeuvres on the vane/TED thermal model, each plan re-simulated on the "
            "plant. The shipped problem files use 30 intervals; this notebook uses coarser grids "
            "so it runs in the test suite."
        ),
        code(
            "import numpy as np\nimport matplotlib.pyplot as plt\n"
            "from IPython.display import Image, display\n"
            "from radopt.ocp import load_ocp, solve_ocp, write_outputs\n"
            "from radopt.spacecraft.loader import PROBLEMS_DIR"
        ),
        md(
            "## The idealised actuator: check against the bang-bang time\n\n"
            "With a box-limited body torque, a rest-to-rest slew held on one axis (the eigenaxis) "
            "has the analytic minimum time T* = 2 sqrt(theta J / tau_max). Left free, the optimum "
            "leaves the eigenaxis (the other axes' torque helps) and is faster still."
        ),
        code(
            "p = load_ocp(PROBLEMS_DIR / 'slew_90deg.toml')\n"
            "from radopt.dynamics.model import AttitudeModel\n"
            "ideal = p.with_(model=AttitudeModel(p.spacecraft, actuator='ideal', srp=False),\n"
            "                intervals=40, substeps=4)\n"
            "r = solve_ocp(ideal, eigenaxis=True)\n"
            "free = solve_ocp(ideal)\n"
            "T_star = 2 * np.sqrt(np.pi / 2 * p.params.inertia_kgm2[0, 0] / ideal.limits.torque_max_Nm[0])\n"
            "print(f'eigenaxis {r.final_time_s:.3f} s, analytic {T_star:.3f} s, free {free.final_time_s:.3f} s')"
        ),
        code(
            "# Key number: the NLP keeps its limits a margin (0.5 %) inside the physical ones, so the\n"
            "# optimum is the bang-bang time at tau_max (1 - margin): T* / sqrt(1 - margin)\n"
            "assert r.outcome == 'solved'  # r.status is a radopt.status.SolveStatus\n"
            "assert abs(r.final_time_s / (T_star / np.sqrt(1 - ideal.limits.margin)) - 1) < 1e-6\n"
            "# ... and the free slew beats it (measured 105.8 s against 115.1 s)\n"
            "assert free.outcome == 'solved' and free.final_time_s < 0.95 * r.final_time_s"
        ),
        md("## The thermal model: 90 deg slew"),
        code(
            "pt = p.with_(intervals=12, substeps=2)\n"
            "rt = solve_ocp(pt)\n"
            "print(rt.status, f'T = {rt.final_time_s:.1f} s, solve {rt.solve_time_s:.1f} s')\n"
            "print(rt.resim.to_dict())\n"
            "write_outputs(pt, rt, OUT / 'slew')\n"
            "display(Image(filename=str(OUT / 'slew' / 'ocp.png')))"
        ),
        code(
            "# Key numbers: ~152 s on this 12-interval grid, slower than the rigid bound T*, and the\n"
            "# plan flown on the plant ends on target within every limit\n"
            "assert T_star < rt.final_time_s < 170.0\n"
            "assert rt.resim.max_violation_rel <= 1e-9\n"
            "assert rt.resim.final_attitude_error_arcsec < 5.0"
        ),
        md(
            "The thermal lag makes the slew slower than the rigid bang-bang bound with the same "
            "dT authority; the temperature differences ramp with a time constant of 46 s on the "
            "long faces (29 s on the end faces; docs/dynamics.md), and the power limit caps how "
            "many pairs run at full difference."
        ),
        md("## Spin-up to 1 RPM about the long axis"),
        code(
            "ps = load_ocp(PROBLEMS_DIR / 'spinup_1rpm.toml').with_(intervals=10, substeps=2)\n"
            "rs = solve_ocp(ps)\n"
            "print(rs.status, f'T = {rs.final_time_s:.1f} s; final rate error '\n"
            '      f"{100 * rs.resim.final_rate_rel_error:.3f} % of 1 RPM")'
        ),
        code(
            "# Key number: the re-simulated final rate is 1 RPM to 1e-4 (measured ~1e-6)\n"
            "assert abs(rs.resim.final_rate_rel_error) < 1e-4"
        ),
    ]


def closed_loop() -> list:
    """Cells of notebooks/04_closed_loop_mpc.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 04 — Closed-loop MPC against a mismatched plant\n\n"
            "The hold scenario (`problems/hold_srp.toml`): inertial hold against solar radiation "
            "pressure, the plant's force gain +10 %, inertia +-5 %, accommodation -5 %, "
            "conductances +-10 % off the controller's model. Shortened to 3 minutes here."
        ),
        code(
            "from IPython.display import Image, display\n"
            "from radopt.mpc.runner import run_closed_loop\n"
            "from radopt.mpc.scenario import load_scenario\n"
            "from radopt.spacecraft.loader import PROBLEMS_DIR\n"
            "import dataclasses\n"
            "# the controllers see the true state here and are tuned for it (NMPC current\n"
            "# weights 1e-3 / 1e-2, torque-MPC w_tau 1e3); notebook 05 flies them on the estimator\n"
            "sc = load_scenario(PROBLEMS_DIR / 'hold_srp.toml', duration_s=180, estimator='truth')\n"
            "sc = dataclasses.replace(sc, torque=dataclasses.replace(sc.torque, w_tau=1e3), nmpc=dataclasses.replace(\n"
            "    sc.nmpc, w_current=1e-3, w_current_rate=1e-2))\n"
            "print('plant force gain', sc.plant_params.force_gain, 'model', sc.controller_params.force_gain)"
        ),
        md("## The three controllers"),
        code(
            "runs = {c: run_closed_loop(sc, c, OUT / c, progress=False) for c in ('full', 'torque', 'pd')}\n"
            "print(f\"{'controller':<10}{'RMS arcsec':>12}{'max arcsec':>12}{'median ms':>11}{'fallbacks':>10}\")\n"
            "for c, r in runs.items():\n"
            "    s = r.summary\n"
            "    print(f\"{c:<10}{s['pointing_rms_arcsec']:>12.4f}{s['pointing_max_arcsec']:>12.4f}\"\n"
            "          f\"{s['solve_time_ms']['median']:>11.3f}{s['fallbacks']:>10d}\")"
        ),
        code(
            "# Key numbers (first 3 min of hold_srp; docs/mpc.md has the 20 min figures): full\n"
            "# NMPC 0.0018 arcsec RMS, torque MPC 0.0063, PD 0.046, no fallbacks\n"
            "rms = {c: r.summary['pointing_rms_arcsec'] for c, r in runs.items()}\n"
            "assert rms['full'] < 0.005 and rms['full'] < rms['torque'] < rms['pd']\n"
            "assert all(r.summary['fallbacks'] == 0 for r in runs.values())"
        ),
        code(
            "# the three controllers on one set of axes (what `radopt compare-controllers` writes)\n"
            "from radopt.mpc.plots import plot_compare\n"
            "display(Image(filename=str(plot_compare(runs, sc, OUT / 'compare_controllers.png'))))\n"
            "for c, r in runs.items():\n"
            "    s = r.summary\n"
            "    print(f\"{c:<7} steady state {s['steady_window_s']} s: RMS \"\n"
            "          f\"{s['steady_pointing_rms_arcsec']:.3g} arcsec, max {s['steady_pointing_max_arcsec']:.3g} arcsec\")"
        ),
        code(
            "# Key numbers: after the transient (the last half of the window) every controller holds\n"
            "# tighter than over the whole window, and the ordering stays full < torque < pd\n"
            "steady = {c: r.summary['steady_pointing_rms_arcsec'] for c, r in runs.items()}\n"
            "assert all(steady[c] <= rms[c] for c in runs)\n"
            "assert steady['full'] < steady['torque'] < steady['pd']"
        ),
        code("display(Image(filename=str(OUT / 'full' / 'closed_loop.png')))"),
        md(
            "## A failed face mid-run\n\nThe whole +x actuator fails at t = 60 s; the allocator "
            "re-plans on the remaining 20 pairs and the hold survives."
        ),
        code(
            "import dataclasses\n"
            "scf = dataclasses.replace(sc, failures=tuple((60.0, i) for i in range(4)))\n"
            "r = run_closed_loop(scf, 'torque', OUT / 'fail', progress=False)\n"
            "print(r.summary['pointing_rms_arcsec'], r.summary['pointing_max_arcsec'])"
        ),
        code(
            "# Key numbers: the failed pairs carry no current from t = 60 s and the hold stays\n"
            "# within 0.05 arcsec (measured max 0.016)\n"
            "assert (r.u[60:, :4] == 0).all()\n"
            "assert r.summary['pointing_max_arcsec'] < 0.05"
        ),
    ]


def estimation() -> list:
    """Cells of notebooks/05_estimation.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 05 — Flying on an estimate: star tracker, gyro, thermistors, MEKF\n\n"
            "The controllers no longer see the plant's true state: a star tracker (6 arcsec "
            "across, 40 arcsec about the boresight, 5 Hz), a tactical MEMS gyro (ARW "
            "4.4e-5 rad/s^0.5, 10 Hz) and a thermistor on every vane feed the MEKF and the "
            "thermal filter of `radopt.estimation` (equations: `docs/estimation.md`). "
            "The run keeps the truth only to score pointing (true attitude vs reference) and "
            "knowledge (estimate vs truth)."
        ),
        code(
            "import numpy as np\n"
            "from IPython.display import Image, display\n"
            "from radopt.mpc.runner import run_closed_loop\n"
            "from radopt.mpc.scenario import load_scenario\n"
            "sc = load_scenario('hold_srp', duration_s=300, estimator='mekf')\n"
            "print(sc.sensors.star_tracker)\nprint(sc.sensors.gyro)"
        ),
        md("## Pointing beside knowledge"),
        code(
            "runs = {c: run_closed_loop(sc, c, OUT / c, progress=False) for c in ('full', 'pd')}\n"
            "for c, r in runs.items():\n"
            "    s, e = r.summary, r.summary['estimation']\n"
            "    kn = np.linalg.norm(e['knowledge_rms_arcsec'])\n"
            "    print(f\"{c:<5} pointing RMS {s['pointing_rms_arcsec']:7.2f} arcsec   \"\n"
            "          f\"knowledge RMS {kn:6.2f} arcsec  (per axis {np.round(e['knowledge_rms_arcsec'], 2)})\"\n"
            "          f\"   filter sigma {np.round(e['filter_sigma_arcsec'], 2)}   NEES {e['nees_mean']:.2f}\")"
        ),
        code(
            "# Key numbers (300 s of hold_srp, seed 1): the filter is consistent (NEES near 3)\n"
            "# and its sigma matches the knowledge error; the controllers fly within a few times\n"
            "# the knowledge error (docs/estimation.md has the 20 min figures)\n"
            "for r in runs.values():\n"
            "    e = r.summary['estimation']\n"
            "    assert 1.5 < e['nees_mean'] < 5.0\n"
            "    ratio = np.array(e['knowledge_rms_arcsec']) / np.array(e['filter_sigma_arcsec'])\n"
            "    assert np.all((ratio > 0.6) & (ratio < 1.6))\n"
            "    assert r.summary['fallbacks'] == 0\n"
            "kn = np.linalg.norm(runs['full'].summary['estimation']['knowledge_rms_arcsec'])\n"
            "assert runs['full'].summary['pointing_rms_arcsec'] < 3 * kn"
        ),
        code("display(Image(filename=str(OUT / 'full' / 'closed_loop.png')))"),
        md(
            "## A star-tracker outage\n\nThe Sun in the star tracker's field of view for "
            "60 s: the MEKF propagates on the gyro, its sigma grows at the gyro's random-walk "
            "rate, and it recovers within a few updates once the tracker is back."
        ),
        code(
            "import dataclasses\n"
            "st = dataclasses.replace(sc.sensors.star_tracker, outages_s=((100.0, 160.0),))\n"
            "sco = dataclasses.replace(sc, sensors=dataclasses.replace(sc.sensors, star_tracker=st))\n"
            "r = run_closed_loop(sco, 'pd', OUT / 'outage', progress=False)\n"
            "sig = r.filter_sigma_arcsec\n"
            "print('cross-boresight sigma before / at the end of / after the outage:',\n"
            "      sig[99, 0].round(2), sig[159, 0].round(2), sig[180, 0].round(2), 'arcsec')"
        ),
        code(
            "# Key numbers: sigma grows about 20x over the 60 s outage and is back within 10 %\n"
            "# of its pre-outage value 20 s after it\n"
            "assert sig[159, 0] > 10 * sig[99, 0]\n"
            "assert sig[180, 0] < 1.1 * sig[99, 0]"
        ),
    ]


def design() -> list:
    """Cells of notebooks/07_design.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 07 — Actuator design: requirements in, a Pareto set of spacecraft files out\n\n"
            "The paper's section 4 sizes the actuator by hand. `radopt.design` makes it a "
            "computation: torque, power, dT and sink-temperature requirements, a mission with a "
            "chamber leak, and a search space (gas, pressure, gap, vane size, pairs per face, "
            "TED module) go in; a Pareto set of hold power against actuator mass comes out, "
            "each design a spacecraft file the toolkit flies. Model, constraints and the full "
            "3U and 6U runs: `docs/design.md`."
        ),
        code(
            "import numpy as np\n"
            "from IPython.display import Image, display\n"
            "from radopt.design import load_design, search, write_outputs, paper_design, CATALOGUE\n"
            "import dataclasses\n"
            "from radopt.design.plots import fig_force_models\n"
            "from radopt.physics import get_gas\n"
            "from radopt.physics.regimes import peak_pressure_Pa, regime_force_per_K_N_per_K\n"
            "pr = load_design('design_3u')\n"
            "print(pr.torque_required_Nm, 'N m per axis;', pr.power_max_W, 'W;', pr.sink_range_K, 'K;',\n"
            "      pr.mission_s / 3.156e7, 'yr;', pr.leak_rate_Pa_m3_per_s, 'Pa m^3/s')"
        ),
        md(
            "## Two force models\n\n"
            "The paper's model (eqs. 1-12) grows without bound as the pressure falls. The "
            "regime-spanning model (`radopt.physics.regimes`) is the free-molecular limit "
            "alpha p A / (4 T) (derived), joined harmonically to a 1/p continuum decay "
            "(assumed), with the maximum at Kn = 0.1 (Selden et al. 2009; referred to the "
            "gap here, an assumption)."
        ),
        code(
            "fig = fig_force_models()\nfig.savefig(OUT / 'force_models.png', dpi=110)\ndisplay(Image(filename=str(OUT / 'force_models.png')))"
        ),
        code(
            "# Key numbers: He, 13 x 3 cm, 1 mm, 293.15 K: the maximum sits at p(Kn = 0.1) = 134.76 Pa\n"
            "# and is alpha A p* / (8 T) = 1.143e-4 N/K, 11x the paper model's 1.037e-5 N/K at 13.52 Pa\n"
            "he = get_gas('He')\n"
            "pk = peak_pressure_Pa(he, 293.15, 1e-3)\n"
            "f_pk = regime_force_per_K_N_per_K(he, pressure_Pa=pk, T_gas_K=293.15, gap_m=1e-3, length_m=0.13, width_m=0.03)\n"
            "assert abs(pk / 134.76 - 1) < 1e-4 and abs(f_pk / 1.143e-4 - 1) < 1e-3"
        ),
        md(
            "## A reduced search\n\n"
            "Two gases, two TED modules and one to four pairs a face keep this notebook short "
            "(`radopt design problems/design_3u.toml` searches the whole space: 240 discrete "
            "choices, about a minute)."
        ),
        code(
            "small = dataclasses.replace(pr, gases=(get_gas('He'), get_gas('Ar')),\n"
            "                            teds=(CATALOGUE['TEC-17-0.6'], CATALOGUE['QC-17-1.0-2.5']),\n"
            "                            pairs_range=(1, 4), starts=2, front_points=3)\n"
            "res = search(small)\n"
            "print(f'{res.n_candidates} choices, {res.n_solves} IPOPT solves, {res.solve_time_s:.1f} s')\n"
            "for i, d in enumerate(res.designs):\n"
            "    print(f\"{'*' if i == res.chosen else ' '}{i:2d} {d.candidate.label:38s} {d.pressure_Pa:6.3g} Pa \"\n"
            '          f"{1e3 * d.gap_m:5.3g} mm {100 * d.vane_length_m:4.3g} x {100 * d.vane_width_m:4.3g} cm  "\n'
            '          f"{d.power_W:9.3g} W {1e3 * d.actuator_mass_kg:6.3g} g  margin {d.torque_margin:7.3g}")'
        ),
        code(
            "out = write_outputs(res, OUT / 'design')\n"
            "for f in ('pareto.png', 'force_vs_pressure.png', 'margins.png'):\n"
            "    display(Image(filename=str(OUT / 'design' / f)))"
        ),
        md("## The chosen design beside the paper's"),
        code(
            "c = out['designs'][out['chosen']]\n"
            "paper, viol = paper_design(small)\n"
            "print('chosen:', {k: c[k] for k in ('gas', 'pressure_Pa', 'gap_m', 'vane_length_m', 'vane_width_m', 'pairs_per_face', 'ted')})\n"
            "print(f\"  mass {1e3 * c['actuator_mass_kg']:.3g} g, hold power {c['power_W']:.3g} W, margin {c['torque_margin']:.3g} \"\n"
            "      f\"(design model), {out['flown_check']['torque_margin']:.3g} (paper model, as flown)\")\n"
            "print(f'paper : He 13.52 Pa, 1 mm, 13 x 3 cm, 4 pairs/face: mass {1e3 * paper.actuator_mass_kg:.3g} g, '\n"
            "      f'hold power {paper.power_W:.3g} W, margin {paper.torque_margin:.3g}')"
        ),
        code(
            "# Key numbers: every design meets the requirement over the sink range and at end of life;\n"
            "# the chosen one is lighter than the paper's (191 g of vanes and TEDs) and still holds\n"
            "# the torque under the paper model the toolkit flies\n"
            "for d in out['designs']:\n"
            "    assert d['torque_margin'] >= 1 - 1e-6 and d['power_W'] <= small.power_max_W\n"
            "    assert small.knudsen_band[0] <= d['kn_range'][0] <= d['kn_range'][1] <= small.knudsen_band[1]\n"
            "assert c['actuator_mass_kg'] < paper.actuator_mass_kg\n"
            "assert abs(paper.actuator_mass_kg / 0.191 - 1) < 0.01\n"
            "assert out['flown_check']['torque_margin'] > 1"
        ),
        md(
            "## Flying it\n\nThe scenario written beside the designs is the shipped `hold_srp`, pointed at the chosen spacecraft file."
        ),
        code(
            "from radopt.mpc.runner import run_closed_loop\n"
            "from radopt.mpc.scenario import load_scenario\n"
            "sc = load_scenario(out['scenario_file'], duration_s=20.0, estimator='truth')\n"
            "run = run_closed_loop(sc, 'pd', OUT / 'fly', progress=False)\n"
            "s = run.summary\n"
            "print(s['status'], s['steps'], 'steps; pointing RMS', round(s['pointing_rms_arcsec'], 3), 'arcsec; peak power',\n"
            "      s['peak_power_W'], 'W')\n"
            "assert s['status'] == 'ok' and s['fallbacks'] == 0"
        ),
    ]


def monte_carlo() -> list:
    """Cells of notebooks/06_monte_carlo.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 06 — Monte Carlo campaigns\n\n"
            'One run says little; a requirement such as "pointing RMS below 30 arcsec in 99.7 % '
            'of runs" is judged over hundreds of dispersed runs. `radopt.campaign` flies a '
            "closed-loop scenario many times on Dask with the plant, sensors, initial state and "
            "failures dispersed (docs/montecarlo.md). First a small campaign live, then the "
            "shipped 200-run campaign's table."
        ),
        code(
            "import dataclasses, json\n"
            "import numpy as np\n"
            "import pyarrow.parquet as pq\n"
            "from IPython.display import Image, display\n"
            "import radopt\n"
            "from radopt.campaign import load_campaign, replay, run_campaign\n"
            "spec = load_campaign('campaign_hold.toml')\n"
            "print(spec.runs, 'runs of', spec.duration_s, 's with the', spec.controller, 'controller')\n"
            "for d in spec.dispersions:\n"
            "    print(f'  {d.key:42s} {d.dist}')"
        ),
        md(
            "## A small campaign, live\n\n"
            "Six 30 s runs of the same campaign with the PD controller on two local Dask workers "
            "(a `LocalCluster`, one single-threaded worker per core)."
        ),
        code(
            "small = dataclasses.replace(load_campaign('campaign_hold.toml', runs=6, duration_s=30.0),\n"
            "                            controller='pd', keep_worst=1)\n"
            "res = run_campaign(small, OUT / 'small', workers=2, progress=False)\n"
            "rep = res.report\n"
            "print(rep['completed'], 'completed,', rep['failed'], 'failed;', f\"{rep['wall_s']:.1f} s\")\n"
            "for r in rep['requirements']:\n"
            "    print(r)\n"
            "rows = pq.read_table(rep['results']).to_pylist()\n"
            "print(f\"{'run':>4}{'force gain':>12}{'inertia x':>11}{'failed pairs':>14}{'RMS arcsec':>12}\")\n"
            "for r in rows:\n"
            "    print(f\"{r['run_id']:>4}{r['mismatch.force_gain']:>12.4f}{r['mismatch.inertia_scale[0]']:>11.4f}\"\n"
            "          f\"{r['failures']:>14}{r['pointing_rms_arcsec']:>12.2f}\")"
        ),
        code(
            "# one run again, exactly: same seed, same dispersed values, full logs and plots\n"
            "again = replay(OUT / 'small', 4, OUT / 'replay_4')\n"
            "print('replay matches the table:', again['matches_table'])\n"
            "display(Image(filename=str(OUT / 'replay_4' / 'closed_loop.png')))"
        ),
        code(
            "# Key numbers: every run completed, the table holds what the plant flew (the uniform\n"
            "# inertia draws inside [0.95, 1.05]), and a replay reproduces its row exactly\n"
            "assert rep['completed'] == 6 and rep['failed'] == 0\n"
            "assert all(0.95 <= r[f'mismatch.inertia_scale[{i}]'] <= 1.05 for r in rows for i in range(3))\n"
            "assert again['matches_table'] and not again['differences']"
        ),
        md(
            "## The shipped campaign: 200 runs of 600 s, full NMPC on the MEKF\n\n"
            "`radopt campaign problems/campaign_hold.toml` on 2 cores; its table and report are "
            "kept in `docs/montecarlo/` (the whole folder, with the worst runs' logs, is what "
            "the command writes under `results/`)."
        ),
        code(
            "from radopt.campaign.plots import plot_campaign, sensitivity\n"
            "DOCS = Path(radopt.__file__).resolve().parents[1] / 'docs' / 'montecarlo'\n"
            "table = pq.read_table(DOCS / 'runs.parquet')\n"
            "summary = json.loads((DOCS / 'summary.json').read_text())\n"
            "big = {r['run_id']: r for r in table.to_pylist()}\n"
            "print(summary['runs'], 'runs,', summary['failed'], 'failed,', f\"{summary['wall_s'] / 60:.1f} min\")\n"
            "for r in summary['requirements']:\n"
            "    verdict = 'passed' if r['passed'] else 'FAILED'\n"
            "    print(f\"{r['metric']} <= {r['max']:g} in {100 * r['quantile']:g} % of runs: {r['value']:.4g} {verdict}\")\n"
            "figs = plot_campaign(spec, big, OUT / 'shipped')\n"
            "display(Image(filename=str(OUT / 'shipped' / 'cdf_pointing_rms_arcsec.png')))\n"
            "display(Image(filename=str(OUT / 'shipped' / 'sensitivity.png')))"
        ),
        code(
            "rho = sensitivity(spec, big, ['pointing_rms_arcsec'])['pointing_rms_arcsec']\n"
            "for k, v in sorted(rho.items(), key=lambda kv: -abs(kv[1] or 0)):\n"
            "    print(f'  {k:44s} {v:+.2f}')"
        ),
        code(
            "# Key numbers: the stored report is the table's own statistics (recomputed here)\n"
            "from radopt.campaign.metrics import requirement_value, statistics\n"
            "p = [r['pointing_rms_arcsec'] for r in big.values()]\n"
            "st = statistics(p)\n"
            "assert len(big) == summary['runs'] == 200\n"
            "assert abs(st['mean'] - summary['metrics']['pointing_rms_arcsec']['mean']) < 1e-9\n"
            "req = summary['requirements'][0]\n"
            "assert requirement_value(p, req['quantile']) == req['value']\n"
            "assert req['passed'] == (req['value'] <= req['max'])"
        ),
    ]


def pointing() -> list:
    """Cells of notebooks/08_pointing.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 08 — Arc-second pointing, scored as pointing engineers score it\n\n"
            "A CubeSat telescope (`telescope_hold`): the payload's fine guidance sensor "
            "measures its line of sight (1 arcsec, 20 Hz), a side-mounted star tracker keeps "
            "the roll, a MEMS gyro fills in between; the TED currents go through a 12-bit DAC. "
            "Pointing is scored as the ECSS-E-ST-60-10C indices (APE, RPE, PDE and the "
            "knowledge AKE, RKE) for the line of sight (LOS), the roll about it and the total "
            "angle, at 99.73 % (`docs/pointing.md`)."
        ),
        code(
            "import numpy as np\n"
            "from IPython.display import Image, display\n"
            "from radopt.mpc.runner import run_closed_loop\n"
            "from radopt.mpc.scenario import load_scenario\n"
            "sc = load_scenario('telescope_hold', duration_s=300)\n"
            "print(sc.sensors.fine_guidance)\nprint(sc.pointing)\n"
            "run = run_closed_loop(sc, 'torque', OUT / 'torque', progress=False)\n"
            "p = run.summary['pointing']\n"
            "for axis in ('los', 'roll', 'total'):\n"
            "    a = p[axis]\n"
            "    print(f\"{axis:<6} RMS {a['rms_arcsec']:6.2f}  APE {a['APE_arcsec']:6.2f}  \"\n"
            "          f\"RPE(10 s) {a['RPE_arcsec']['10']:6.2f}  PDE {a['PDE_arcsec']:6.2f}   \"\n"
            "          f\"knowledge RMS {a['knowledge_rms_arcsec']:6.2f}  AKE {a['AKE_arcsec']:6.2f}\")"
        ),
        code("display(Image(filename=str(OUT / 'torque' / 'pointing.png')))"),
        md(
            "## An index by hand\n\nThe APE is the 99.73 % quantile of the LOS error's "
            "magnitude over the scored window; the RPE(10 s) that of the error minus the mean "
            "of its 10 s window. Rebuilt here from the run's error series:"
        ),
        code(
            "from radopt.units import ARCSEC_RAD\n"
            "t, err, _, _ = run.pointing_errors\n"
            "lo, hi = p['window_s']\n"
            "m = (t >= lo) & (t <= hi)\n"
            "los = err.los[m] / ARCSEC_RAD\n"
            "ape = np.quantile(np.linalg.norm(los, axis=1), 0.9973)\n"
            "tw = t[m]\n"
            "rpe = []\n"
            "for i in range(int((hi - lo) // 10)):\n"
            "    w = (tw >= lo + 10 * i) & (tw < lo + 10 * (i + 1))\n"
            "    rpe += list(np.linalg.norm(los[w] - los[w].mean(axis=0), axis=1))\n"
            "rpe10 = np.quantile(rpe, 0.9973)\n"
            'print(f\'APE {ape:.3f} (summary {p["los"]["APE_arcsec"]:.3f}), \'\n'
            '      f\'RPE(10 s) {rpe10:.3f} (summary {p["los"]["RPE_arcsec"]["10"]:.3f}) arcsec\')\n'
            "# Key numbers: the hand route equals the library's\n"
            "assert abs(ape - p['los']['APE_arcsec']) < 1e-9\n"
            "assert abs(rpe10 - p['los']['RPE_arcsec']['10']) < 1e-9\n"
            "# the controller adds nothing to the line-of-sight knowledge\n"
            "assert p['los']['rms_arcsec'] <= p['los']['knowledge_rms_arcsec']"
        ),
        md(
            "## What keeps it from an arc-second: the error budget\n\n"
            "`radopt budget` flies the scenario with one error source switched off at a time "
            "on the same seed; a source's contribution is sqrt(total^2 - without^2). A short "
            "one here (three sources, 200 s); `docs/pointing.md` has the whole budget."
        ),
        code(
            "from radopt.campaign.budget import error_budget\n"
            "b = error_budget('telescope_hold', controller='torque', seeds=(1,), duration_s=200,\n"
            "                 sources=('gyro_arw', 'fine_guidance_noise', 'srp'), out_dir=OUT / 'budget',\n"
            "                 progress=False)\n"
            "k = 'los knowledge_rms_arcsec'\n"
            "print('total', round(b.total[k], 3), 'arcsec LOS knowledge RMS')\n"
            "for s, c in b.contributions.items():\n"
            "    print(f'  {s:<22} {c[k]:.3f}')\n"
            "display(Image(filename=str(OUT / 'budget' / 'budget.png')))"
        ),
        code(
            "# Key numbers: with the shipped MEMS gyro (9 arcsec/s^0.5) the gyro's random walk\n"
            "# dominates the knowledge; SRP does not touch it\n"
            "c = b.contributions\n"
            "assert c['gyro_arw'][k] > c['fine_guidance_noise'][k]\n"
            "assert c['srp'][k] < 0.1 * b.total[k]"
        ),
    ]


def orbit() -> list:
    """Cells of notebooks/09_orbit.ipynb."""
    md, code = new_markdown_cell, new_code_cell
    return [
        md(
            "# 09 — One orbit: the environment a CubeSat meets, and nadir pointing through it\n\n"
            "`leo_nadir`: a 3U in a 500 km Sun-synchronous orbit at the March equinox (the Sun "
            "in the orbit plane: the longest eclipses), nadir pointing on the MEKF against all "
            "four disturbances of low Earth orbit: SRP scaled by the Earth's shadow, gravity "
            "gradient, drag in NRLMSIS 2.1's thermosphere and a 5 mA m^2 residual dipole in "
            "IGRF-14's field (`docs/environment.md`). One orbit here (5677 s; a test run "
            "with RADOPT_SHORT set flies 600 s)."
        ),
        code(
            "import math, os\n"
            "import numpy as np\n"
            "from IPython.display import Image, display\n"
            "from radopt.mpc.runner import run_closed_loop\n"
            "from radopt.mpc.scenario import load_scenario\n"
            "duration = 600.0 if os.environ.get('RADOPT_SHORT') else 5677.0\n"
            "sc = load_scenario('leo_nadir', duration_s=duration)\n"
            "run = run_closed_loop(sc, 'torque', OUT / 'leo_nadir', progress=False)\n"
            "env = run.summary['environment']\n"
            "print('eclipse fraction', round(env['eclipse_fraction'], 4),\n"
            "      'penumbra fraction', round(env['penumbra_fraction'], 5))\n"
            "print('eclipses [entry, exit] s:', [[round(a), round(b)] for a, b in env['eclipses_s']])\n"
            "for s in ('srp', 'gravity_gradient', 'aero', 'magnetic'):\n"
            "    print(f\"{s:<17} rms {env['torque_rms_Nm'][s]:.2e}  max {env['torque_max_Nm'][s]:.2e} N m\")\n"
            "print('sink K', env['sink_temperature_K'], ' Knudsen', np.round(env['knudsen'], 4))"
        ),
        code("display(Image(filename=str(OUT / 'leo_nadir' / 'environment.png')))"),
        md(
            "## The eclipse against its closed form\n\n"
            "With the Sun in the orbit plane the Earth's cylinder of shadow takes asin(R_E / r) "
            "/ pi of the orbit. Its edge lies in the middle of the penumbra (8.4 s at 500 km: "
            "the Sun's disc, 2a = 9.3 mrad, crossed at the orbit rate), so an eclipse counted "
            "from the first sample not wholly lit to the first wholly lit again lasts the "
            "cylinder's time plus one penumbra."
        ),
        code(
            "r = 6378.137e3 + 500e3\n"
            "closed = math.asin(6378.137e3 / r) / math.pi\n"
            "print(f'cylinder closed form {closed:.4f} of an orbit = {closed * 5677:.0f} s')\n"
            "for a, b in env['eclipses_s']:\n"
            "    print(f'eclipse {a:7.1f} .. {b:7.1f} s: {b - a:6.1f} s')\n"
            "# Key numbers: a whole eclipse lasts the closed form's time + 8.4 s within 0.5 %\n"
            "whole = [b - a for a, b in env['eclipses_s'] if 0 < a and b < run.t_s[-1]]\n"
            "want = closed * 5677 + 8.4\n"
            "assert all(abs(d - want) < 0.005 * want for d in whole)\n"
            "assert duration < 2000 or len(whole) == 1"
        ),
        md(
            "## Nadir pointing, scored as ECSS indices on the line of sight\n\n"
            "The reference turns at the orbit rate (1.1e-3 rad/s); the controller tracks it "
            "as a trajectory with the rate fed forward."
        ),
        code(
            "p = run.summary['pointing']\n"
            "for axis in ('los', 'roll'):\n"
            "    a = p[axis]\n"
            "    print(f\"{axis:<5} RMS {a['rms_arcsec']:6.2f}  APE {a['APE_arcsec']:6.2f}  \"\n"
            "          f\"RPE(10 s) {a['RPE_arcsec']['10']:6.2f}  knowledge RMS {a['knowledge_rms_arcsec']:6.2f}\")\n"
            "display(Image(filename=str(OUT / 'leo_nadir' / 'pointing.png')))\n"
            "# Key numbers: the limits held, and the line of sight within 3x its knowledge\n"
            "assert run.summary['limits_violated'] is None\n"
            "assert p['los']['rms_arcsec'] < 3 * p['los']['knowledge_rms_arcsec']"
        ),
    ]


NOTEBOOKS = [
    NotebookSpec("01_paper_reproduction.ipynb", paper_reproduction),
    NotebookSpec("02_allocation.ipynb", allocation),
    NotebookSpec("03_slew_and_spinup.ipynb", slew_and_spinup),
    NotebookSpec("04_closed_loop_mpc.ipynb", closed_loop),
    NotebookSpec("05_estimation.ipynb", estimation),
    NotebookSpec("06_monte_carlo.ipynb", monte_carlo),
    NotebookSpec("07_design.ipynb", design),
    NotebookSpec("08_pointing.ipynb", pointing),
    NotebookSpec("09_orbit.ipynb", orbit),
]
"""Every notebook, in order: add a new one here (see the module docstring)."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--execute", action="store_true", help="run them and store the outputs")
    ap.add_argument("names", nargs="*", help="only these notebooks (file names)")
    args = ap.parse_args(argv)
    known = {s.name for s in NOTEBOOKS}
    unknown = sorted(set(args.names) - known)
    if unknown:
        ap.error(f"unknown notebook(s) {unknown}; one of {sorted(known)}")
    for spec in NOTEBOOKS:
        if not args.names or spec.name in args.names:
            print(("executing " if args.execute else "writing ") + spec.name, flush=True)
            write(spec, run=args.execute)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
