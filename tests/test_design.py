"""Actuator design (radopt.design): problem file, layout, search, outputs and the CLI.

Truth: the analytic force maximum (pressure and value worked out by hand), radopt paper
table1's force per kelvin, the torque margin recomputed from the written spacecraft file by
hand (pressure decay, force, LP authority), and requirements no design can meet.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from radopt.cli import main
from radopt.design import (
    CATALOGUE,
    PAPER_POINT,
    DesignInfeasible,
    build_layout,
    evaluate_point,
    load_design,
    search,
)
from radopt.design.solve import pareto_filter
from radopt.errors import InputError
from radopt.physics import get_gas
from radopt.physics.constants import BOLTZMANN_J_PER_K as K_B
from radopt.problems import PROBLEMS_DIR
from radopt.spacecraft import geometry_report, load_spacecraft
from radopt.spacecraft.geometry import max_torque_along, torque_arms

SMALL = """
[design]
spacecraft = "spacecraft/cubesat_3u.toml"
torque_required_Nm = {torque}
power_max_W = {power}
dT_max_K = 2.0
sink_temperature_K = {sink}
mission_years = {years}
leak_rate_Pa_m3_per_s = 1.0e-12
faces = ["+x", "-x", "+y", "-y"]

[space]
gases = {gases}
pressure_Pa = {pressure}
gap_m = {gap}
vane_length_m = {length}
vane_width_m = {width}
pairs_per_face = {pairs}
ted = {teds}

[objective]
minimise = {minimise}
starts = 2
front_points = 2
"""

DEFAULTS = dict(
    torque=2.1e-8,
    power=0.05,
    sink="[263.0, 313.0]",
    years=3.0,
    gases='["Ar"]',
    pressure="[0.1, 100.0]",
    gap="[2.0e-4, 5.0e-3]",
    length="[0.02, 0.15]",
    width="[0.01, 0.04]",
    pairs="[2, 3]",
    teds='["TEC-17-0.6", "QC-17-1.0-2.5"]',
    minimise='["power_W", "actuator_mass_kg"]',
)


def _write(tmp_path: Path, name: str = "small.toml", **kw) -> Path:
    path = tmp_path / name
    path.write_text(SMALL.format(**{**DEFAULTS, **kw}))
    return path


# --- the problem file ------------------------------------------------------------------------


def test_shipped_design_problems_load_with_the_issue_keys():
    pr = load_design("design_3u")
    assert pr.torque_required_Nm == 2.1e-8 and pr.power_max_W == 0.05 and pr.dT_max_K == 2.0
    assert pr.sink_range_K == (263.0, 313.0)
    assert pr.mission_s == pytest.approx(3.0 * 365.25 * 86400)
    assert [g.symbol for g in pr.gases] == ["He", "Ar", "N2"]
    assert pr.pairs_range == (1, 8) and pr.objectives == ("power_W", "actuator_mass_kg")
    assert pr.spacecraft.name == "cubesat_3u" and pr.faces == ("+x", "-x", "+y", "-y")
    six = load_design("design_6u")
    assert six.spacecraft.name == "cubesat_6u" and six.faces == ("+x", "-x", "+y", "-y")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            ("leak_rate_Pa_m3_per_s = 1.0e-12", "leak_rate_Pa_m3_per_s = 1.0e-12\nleak_rate = 1"),
            r"small.toml: design.leak_rate: unknown key",
        ),
        (
            ("pressure_Pa = [0.1, 100.0]", "pressure_Pa = [100.0, 0.1]"),
            r"small.toml: space.pressure_Pa: \[low, high\] with low <= high",
        ),
        (
            ('ted = ["TEC-17-0.6", "QC-17-1.0-2.5"]', 'ted = ["QC-99"]'),
            r"small.toml: space.ted: unknown TED module 'QC-99'; known: QC-17-1.0-2.5",
        ),
        (('gases = ["Ar"]', 'gases = ["Xe"]'), r"small.toml: space.gases: unknown gas 'Xe'"),
        (
            ("pairs_per_face = [2, 3]", "pairs_per_face = [2, 2.5]"),
            r"space.pairs_per_face: expected whole numbers",
        ),
        (
            ('minimise = ["power_W", "actuator_mass_kg"]', 'minimise = ["cost"]'),
            r"objective.minimise: unknown objective 'cost'",
        ),
        (("dT_max_K = 2.0", "dT_max_K = -2.0"), r"design.dT_max_K: must be >= 0.001 K, got -2.0"),
    ],
)
def test_bad_design_files_name_file_key_and_value(tmp_path, edit, message):
    path = _write(tmp_path)
    path.write_text(path.read_text().replace(*edit))
    with pytest.raises(InputError, match=message):
        load_design(path)


# --- catalogue and layout ---------------------------------------------------------------------


def test_ted_catalogue_scaling():
    base = CATALOGUE["QC-17-1.0-2.5"]
    assert (base.seebeck_V_per_K, base.resistance_ohm, base.conductance_W_per_K) == (
        6.3e-3,
        0.52,
        0.027,
    )  # the toolkit's default TED
    small = CATALOGUE["TEC-7-1.0"]  # 7 couples: S 6.3e-3 * 7/17 = 2.5941e-3 V/K, R 0.21412 Ohm
    assert small.seebeck_V_per_K == pytest.approx(2.5941e-3, rel=1e-4)
    assert small.resistance_ohm == pytest.approx(0.21412, rel=1e-4)
    thin = CATALOGUE["TEC-17-0.6"]  # legs 0.6 mm: area 0.36 -> R / 0.36, K * 0.36, I_max * 0.36
    assert thin.resistance_ohm == pytest.approx(1.44444, rel=1e-5)
    assert thin.current_max_A == pytest.approx(1.008, rel=1e-12)
    # mass: 2 plates (8.163 mm)^2 x 0.6 mm x 3900 + 34 legs 1 mm^2 x 1.5 mm x 7700 = 0.7046 g
    assert base.mass_kg == pytest.approx(0.7046e-3, rel=1e-3)


def test_paper_grid_is_the_shipped_3u_layout():
    sc = load_spacecraft("cubesat_3u")
    lay = build_layout(("+x", "-x", "+y", "-y"), (2, 2), sc.dimensions_m, sc.com_offset_m)
    shipped = [p for p in sc.pairs if p.face in lay.faces]
    # the same cells (the shipped file rounds the 8.5125 cm cell centre to 8.5 cm)
    got = sorted(map(tuple, np.round(lay.positions_m, 3)))
    want = sorted(tuple(np.round(p.position_m, 3)) for p in shipped)
    assert got == want
    # pure-axis authority per unit box about x: 4 z-pushing pairs on the +-y faces at |y| = 5 cm,
    # 4 y-pushing pairs on the +-x faces at |z| = 8.5125 cm, 4 z-pushing pairs on the +-x faces
    # at |y| = 2.5 cm: 0.2 + 0.3405 + 0.1 = 0.6405 m; about z: 8 pairs x 5 cm = 0.4 m
    assert lay.authority_per_unit == pytest.approx([0.6405, 0.6405, 0.4], rel=1e-9)
    # and the shipped file's own arms (cells at 8.5 instead of 8.5125 cm) agree to 0.2 %
    A = torque_arms(sc)[:, : len(shipped)]
    want_auth = [max_torque_along(A, np.ones(A.shape[1]), e) for e in np.eye(3)]
    assert lay.authority_per_unit == pytest.approx(want_auth, rel=2e-3)
    # one pair a face still reaches all three axes (checkerboard offset on the minus faces)
    one = build_layout(lay.faces, (1, 1), sc.dimensions_m, sc.com_offset_m)
    assert one.full_rank and np.all(one.authority_per_unit > 0)


def test_pareto_filter_keeps_only_non_dominated_points():
    class P:
        def __init__(self, a, b):
            self.v = {"power_W": a, "actuator_mass_kg": b}

        def objective(self, name):
            return self.v[name]

    pts = [P(1, 5), P(2, 3), P(3, 3.5), P(4, 1), P(2.0000001, 3.0)]
    front = pareto_filter(pts, ("power_W", "actuator_mass_kg"))
    assert [(p.v["power_W"], p.v["actuator_mass_kg"]) for p in front] == [(1, 5), (2, 3), (4, 1)]


# --- the issue's truths -----------------------------------------------------------------------


def test_paper_design_point_gives_table1_force_per_kelvin(capsys):
    pr = load_design("design_3u")
    gas = get_gas(PAPER_POINT["gas"])
    d, viol = evaluate_point(
        pr,
        gas,
        CATALOGUE["QC-17-1.0-2.5"],
        (2, 2),
        pressure_Pa=13.52,
        gap_m=1e-3,
        vane_length_m=0.13,
        vane_width_m=0.03,
    )
    assert main(["paper", "table1", "--json"]) == 0
    rows = {r["gas"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert pr.reference_temperature_K == 293.15  # table1's default temperature
    assert d.force_per_K_paper_N == pytest.approx(rows["He"]["force_per_K_per_pair_N"], rel=1e-12)
    # by hand (eqs. 1-12): phi = 15/(32 sqrt(2) pi) k / (260 pm)^2 = 2.15483e-5 N/(K m),
    # lambda = 1.347602e-2 / 13.52 = 0.996747 mm; F_N = 1.49 phi lambda 0.32 m / 1 mm
    # = 1.024081e-5 N/K; shear 0.5 phi 0.51 (l' + w') min(d/W_grad, 1) = 1.26488e-7 N/K
    assert d.force_per_K_paper_N == pytest.approx(1.024081e-5 + 1.26488e-7, rel=1e-5)
    assert not any(v > 1e-7 for v in viol.values())  # the paper's design meets the requirement


def test_optimum_pressure_is_the_analytic_force_maximum(tmp_path):
    # paper vane, gap and gas fixed; minimise the hold dT (i.e. maximise the force per kelvin)
    path = _write(
        tmp_path,
        gases='["He"]',
        pressure="[1.0, 1000.0]",
        gap="[1.0e-3, 1.0e-3]",
        length="[0.13, 0.13]",
        width="[0.03, 0.03]",
        pairs="[4, 4]",
        teds='["QC-17-1.0-2.5"]',
        sink="[293.15, 293.15]",
        years=0.0,
        minimise='["dT_hold_K"]',
    )
    res = search(load_design(path))
    grid = [d for d in res.designs if d.candidate.layout.cells == (2, 2)]
    assert grid, res.designs
    # independent: Kn = lambda/d = 0.1 at p = k T / (sqrt(2) pi d_m^2 * 0.1 * 1 mm)
    #   = 1.380649e-23 * 293.15 / (4.442883 * 6.76e-20 * 1e-4) = 134.7602 Pa
    p_star = K_B * 293.15 / (math.sqrt(2) * math.pi * (260e-12) ** 2 * 0.1 * 1e-3)
    assert p_star == pytest.approx(134.7602, rel=1e-6)
    assert grid[0].pressure_Pa == pytest.approx(p_star, rel=1e-4)
    # and the force there is the maximum alpha A p*/(8 T) = 1.142922e-4 N/K
    assert grid[0].force_per_K_N == pytest.approx(0.51 * 3.9e-3 * p_star / (8 * 293.15), rel=1e-6)


def test_unmeetable_torque_names_torque_authority(tmp_path, capsys):
    path = _write(tmp_path, torque=1.0e-3, pairs="[1, 2]", teds='["TEC-17-0.6"]')
    with pytest.raises(DesignInfeasible) as exc:
        search(load_design(path))
    assert exc.value.binding == "torque_authority"
    assert "binding constraint: torque_authority" in str(exc.value)
    # the CLI: one line naming it, exit 1 (a failed run, not bad input)
    assert main(["design", str(path), "--out", str(tmp_path / "out"), "--json"]) == 1
    assert "binding constraint: torque_authority" in capsys.readouterr().err


def test_unmeetable_power_budget_names_power_budget(tmp_path):
    path = _write(tmp_path, power=1e-9, pairs="[1, 2]", teds='["TEC-17-0.6"]')
    with pytest.raises(DesignInfeasible) as exc:
        search(load_design(path))
    assert exc.value.binding == "power_budget", str(exc.value)


def test_vanes_that_cannot_fit_name_vane_fit(tmp_path):
    # 8 pairs of >= 13 x 3 cm on a 34.05 x 10 cm face: grids 1x8, 2x4 leave 1.25, 2.5 cm
    # of width a cell, 4x2, 8x1 leave 8.5, 4.26 cm of length: none fits
    path = _write(
        tmp_path, length="[0.13, 0.15]", width="[0.03, 0.04]", pairs="[8, 8]", teds='["TEC-17-0.6"]'
    )
    pr = load_design(path)
    with pytest.raises(DesignInfeasible) as exc:
        search(pr)
    assert exc.value.binding == "vane_fit"


def test_a_leak_missed_by_millions_is_blamed_not_the_vanes_it_would_grow(tmp_path):
    # 1e-3 Pa m^3/s over 3 years from chambers of ~8 x 13 x 4 x 1 cm at <= 100 Pa loses
    # ~1e6 fills; 6-8 pairs of 1-4 cm wide vanes on a 10 cm face can also overflow their
    # cells. The elastic step that tests vane_fit gave the leak's slack 1e-6 per unit: 2.6
    # at 2.6e6, so widening the vanes past their cells (and blaming vane_fit, a factor 1.2)
    # was cheaper than holding them. The vanes fit; the leak is the reason.
    path = _write(tmp_path, gases='["He"]', pairs="[6, 8]", teds='["TEC-17-0.6"]')
    path.write_text(
        path.read_text().replace(
            "leak_rate_Pa_m3_per_s = 1.0e-12", "leak_rate_Pa_m3_per_s = 1.0e-3"
        )
    )
    with pytest.raises(DesignInfeasible) as exc:
        search(load_design(path))
    assert exc.value.binding == "leak", str(exc.value)
    assert "vane_fit" not in exc.value.shortfall, str(exc.value)
    assert exc.value.shortfall["leak"] > 1e5


# --- end to end: CLI, written files, the toolkit flying the result -----------------------------

ISSUE_KEYS = [
    "gas",
    "pressure_Pa",
    "gap_m",
    "vane_length_m",
    "vane_width_m",
    "pairs_per_face",
    "ted",
    "power_W",
    "actuator_mass_kg",
    "torque_margin",
    "kn_range",
    "spacecraft_file",
]


def test_cli_design_writes_a_pareto_set_the_toolkit_flies(tmp_path, capsys):
    path = _write(tmp_path)
    out = tmp_path / "out"
    assert main(["design", str(path), "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"designs", "chosen", "solve_time_s"}
    assert isinstance(d["chosen"], int) and 0 <= d["chosen"] < len(d["designs"])
    assert isinstance(d["solve_time_s"], float) and d["solve_time_s"] > 0
    assert json.loads((out / "design.json").read_text())["chosen"] == d["chosen"]
    designs = d["designs"]
    assert len(designs) >= 2
    for x in designs:
        assert list(x)[: len(ISSUE_KEYS)] == ISSUE_KEYS
        assert x["torque_margin"] >= 1 - 1e-6 and x["power_W"] <= 0.05
        assert 1e-3 <= x["kn_range"][0] <= x["kn_range"][1] <= 10.0
        sc = load_spacecraft(x["spacecraft_file"])  # loads as it is
        assert sc.n_pairs == 4 * x["pairs_per_face"]
        assert sc.pairs[0].pressure_Pa == x["pressure_Pa"] and sc.pairs[0].vane.gap_m == x["gap_m"]
    # a Pareto set: sorted by power, so the mass falls strictly
    power = [x["power_W"] for x in designs]
    mass = [x["actuator_mass_kg"] for x in designs]
    assert power == sorted(power) and all(b < a for a, b in zip(mass, mass[1:], strict=False))

    # the torque margin recomputed by hand from the written file, at the cold end of life:
    x = designs[d["chosen"]]
    sc = load_spacecraft(x["spacecraft_file"])
    gas, T_ref = get_gas(x["gas"]), 293.15
    p, gap, l, w = x["pressure_Pa"], x["gap_m"], x["vane_length_m"], x["vane_width_m"]
    V = x["pairs_per_face"] * l * w * 0.01  # chamber: the face's cells x 1 cm depth
    t = 3.0 * 365.25 * 86400
    T = 263.0
    p_eol = (p - 1e-12 * t / V) * T / T_ref  # constant-throughput leak, then sealed at 263 K
    lam = K_B * T / (math.sqrt(2) * math.pi * gas.diameter_ref_m**2 * p_eol)
    p_pk = p_eol * (lam / gap) / 0.1  # the pressure at which lambda/gap = 0.1 (lambda ~ 1/p)
    f = gas.alpha * p_eol * l * w / (4 * T) / (1 + (p_eol / p_pk) ** 2)
    A = torque_arms(sc)
    auth = [max_torque_along(A * f, np.full(A.shape[1], 2.0), e) for e in np.eye(3)]
    assert min(auth) / 2.1e-8 == pytest.approx(x["torque_margin"], rel=1e-6)

    # the flown (paper) model's authority is what radopt geometry reports for the file
    assert main(["geometry", "--spacecraft", x["spacecraft_file"], "--json"]) == 0
    geo = json.loads(capsys.readouterr().out)
    assert geo["axis_authority_Nm"] == pytest.approx(d["flown_check"]["axis_authority_Nm"])
    assert geo["axis_authority_Nm"] == pytest.approx(geometry_report(sc).axis_authority_Nm)
    assert d["flown_check"]["torque_margin"] > 1  # it holds the requirement as flown too

    # radopt mpc flies the scenario written beside it
    scen = d["scenario_file"]
    assert Path(scen).parent == out
    argv = [
        "mpc",
        scen,
        "--controller",
        "pd",
        "--duration",
        "20",
        "--estimator",
        "truth",
        "--json",
        "--out",
        str(tmp_path / "mpc"),
    ]
    assert main(argv) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["status"] == "ok" and run["steps"] == 20
    assert run["pointing_max_arcsec"] < 60.0  # holds (starts on target, truth state)
    for fig in ("pareto.png", "force_vs_pressure.png", "margins.png", "force_models.png"):
        assert (out / fig).stat().st_size > 10_000


def test_design_doc_key_table_is_current():
    from radopt.config import keys_markdown
    from radopt.design.problem import KEYS

    doc = (Path(__file__).resolve().parents[1] / "docs" / "design.md").read_text()
    assert keys_markdown(KEYS) in doc, "paste keys_markdown(radopt.design.problem.KEYS)"


def test_shipped_problem_dir_holds_both_design_files():
    assert (PROBLEMS_DIR / "design_3u.toml").is_file()
    assert (PROBLEMS_DIR / "design_6u.toml").is_file()
    assert load_spacecraft("cubesat_6u").n_pairs == 16
