"""Issue 14, "a CLI that behaves": --version and provenance in every summary, verdicts that
follow the numbers, Knudsen-band warnings, the closed-loop / OCP file mix-up, full-ipopt,
warnings routed to the logger, and no heavy import on the allocate path."""

import hashlib
import json
import logging
import subprocess
import sys
import warnings

import pytest

from radopt.cli import main
from radopt.spacecraft.loader import PROBLEMS_DIR

HOLD = PROBLEMS_DIR / "hold_srp.toml"
SC3U = PROBLEMS_DIR / "spacecraft" / "cubesat_3u.toml"


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


# -- 4: version and provenance ------------------------------------------------------------------


def test_version(capsys):
    from radopt import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"radopt {__version__}"


def test_provenance_helper(tmp_path, monkeypatch):
    from radopt import provenance as prov

    f = tmp_path / "a.toml"
    f.write_text("x = 1\n")
    d = prov.provenance([f, None, f], 7)
    assert set(d) == {"radopt_version", "git_commit", "git_dirty", "input_files", "seed"}
    assert d["input_files"] == [{"path": str(f), "sha256": sha(f)}] and d["seed"] == 7
    # from this checkout: the commit git rev-parse gives
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=PROBLEMS_DIR, capture_output=True, text=True
    )
    if head.returncode == 0:
        assert d["git_commit"] == head.stdout.strip()
    # not a checkout (or no git): None, quietly
    prov._git_state.cache_clear()

    def no_git(*a, **k):
        raise FileNotFoundError("git")

    monkeypatch.setattr(prov.subprocess, "run", no_git)
    try:
        assert prov.provenance([], None)["git_commit"] is None
    finally:
        prov._git_state.cache_clear()


def test_mpc_summary_records_provenance(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["mpc", str(HOLD), "--controller", "pd", "--duration", "2", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    p = s["provenance"]
    assert [x["sha256"] for x in p["input_files"]] == [sha(HOLD), sha(SC3U)]
    assert p["seed"] == 1 and p["radopt_version"]
    assert "limits" in s and s["limits"]["power_max_W"]["value"] == 0.05


def test_simulate_summary_records_provenance(tmp_path):
    f = tmp_path / "ol.toml"
    f.write_text(
        (PROBLEMS_DIR / "open_loop_step.toml")
        .read_text()
        .replace("duration_s = 600.0", "duration_s = 4.0")
        .replace("t_s = 300.0", "t_s = 2.0")
        .replace('spacecraft = "spacecraft/cubesat_3u.toml"', f'spacecraft = "{SC3U}"')
    )
    out = tmp_path / "o"
    assert main(["simulate", str(f), "--out", str(out), "--json"]) == 0
    p = json.loads((out / "summary.json").read_text())["provenance"]
    assert [x["sha256"] for x in p["input_files"]] == [sha(f), sha(SC3U)]


def test_solve_summary_records_provenance(tmp_path):
    f = tmp_path / "ideal.toml"
    f.write_text(
        '[problem]\nname = "ideal"\nactuator = "ideal"\nobjective = "min_time"\n'
        '[maneuver]\ntype = "slew"\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n'
        "[grid]\nintervals = 10\n[disturbances]\nsrp = false\n"
    )
    out = tmp_path / "o"
    assert main(["solve", str(f), "--out", str(out), "--json"]) == 0
    p = json.loads((out / "summary.json").read_text())["provenance"]
    assert [x["sha256"] for x in p["input_files"]] == [sha(f), sha(SC3U)]
    assert p["seed"] is None


# -- 5: the table 1 verdict follows the numbers ---------------------------------------------------


def test_table1_verdict_follows_the_numbers(capsys):
    from radopt.reproduction.table1 import REPRODUCED_TOLERANCE, reproduce_table1

    assert REPRODUCED_TOLERANCE == 0.01
    assert main(["paper", "table1", "--temperature", "250"]) == 0
    text = capsys.readouterr().out
    assert "Pressure column NOT REPRODUCED" in text and "15.14 %" in text
    assert "Pressure column REPRODUCED" not in text
    t250 = reproduce_table1(250.0).to_dict()
    assert t250["pressure_column_reproduced"] is False
    assert t250["worst_pressure_rel_diff"] > REPRODUCED_TOLERANCE
    t = reproduce_table1()
    assert t.pressure_reproduced and t.worst_pressure_rel_diff < 0.006
    assert any(n.startswith("Pressure column REPRODUCED") for n in t.notes)


# -- 3: a fill pressure outside the model's Knudsen band ------------------------------------------


@pytest.mark.parametrize(("pressure", "kn"), [("1.0", "13.5"), ("100000.0", "0.000135")])
def test_pressure_outside_the_knudsen_band_warns(tmp_path, caplog, capsys, pressure, kn):
    from radopt.spacecraft.loader import load_spacecraft

    f = tmp_path / "sc.toml"
    f.write_text(SC3U.read_text().replace("pressure_Pa = 13.52", f"pressure_Pa = {pressure}"))
    with caplog.at_level(logging.WARNING, logger="radopt"):
        load_spacecraft(f)
    msgs = [r.getMessage() for r in caplog.records if r.name == "radopt"]
    assert len(msgs) == 1, msgs
    assert f"pressure_Pa = {float(pressure):g} Pa" in msgs[0] and f"Kn = {kn}" in msgs[0]
    assert "[0.001, 10]" in msgs[0]
    assert main(["geometry", "--spacecraft", str(f)]) == 0
    assert "WARNING: sc.toml: pressure_Pa" in capsys.readouterr().out
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="radopt"):
        load_spacecraft(SC3U)  # 13.52 Pa: Kn ~ 1, in the band: no word
    assert not caplog.records


# -- 6: options and file kinds --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["hold_srp", str(HOLD)])
def test_solve_given_a_scenario_says_use_mpc(name, capsys):
    assert main(["solve", name]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "closed-loop scenario" in err and "use radopt mpc" in err


def test_duration_beyond_the_file_is_refused(capsys, tmp_path):
    rc = main(["mpc", str(HOLD), "--duration", "5000", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "--duration" in err and "longer than the scenario's duration_s" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["geometry", "--spacecraft", "cubesat_3u", "--json"],
        ["allocate", "--torque=0,0,1e-8", "--spacecraft", "cubesat_3u", "--json"],
        [
            "allocators",
            "compare",
            "--n",
            "2",
            "--methods",
            "active-set",
            "--spacecraft",
            "cubesat_3u",
            "--json",
        ],
    ],
)
def test_spacecraft_by_name_everywhere(argv, capsys):
    assert main(argv) == 0
    json.loads(capsys.readouterr().out)


def test_full_ipopt_is_accepted_where_the_docs_list_it(tmp_path, capsys):
    from radopt.mpc.registry import CONTROLLERS

    assert "full-ipopt" in CONTROLLERS
    # a 2-interval horizon: IPOPT's exact Hessian of the 10-interval NLP takes ~40 s to build
    short = tmp_path / "hold_h2.toml"
    text = HOLD.read_text()
    assert "[nmpc]\nhorizon = 10\n" in text
    short.write_text(text.replace("[nmpc]\nhorizon = 10\n", "[nmpc]\nhorizon = 2\n"))
    rc = main(
        [
            "compare-controllers",
            str(short),
            "--controllers",
            "pd,full-ipopt",
            "--duration",
            "1",
            "--estimator",
            "truth",
            "--out",
            str(tmp_path / "c"),
            "--json",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and [r["controller"] for r in d["controllers"]] == ["pd", "full-ipopt"]
    assert main(["mpc", str(HOLD), "--controller", "bogus"]) == 2
    assert "full-ipopt" in capsys.readouterr().err  # the error lists it


# -- 7: warnings go to the logger ------------------------------------------------------------------


def test_cvxpy_and_casadi_warnings_go_to_the_logger(capsys, caplog):
    import casadi as ca

    from radopt.log import route_warnings_to_logger

    restore = route_warnings_to_logger()
    try:
        with caplog.at_level(logging.WARNING, logger="radopt"):
            warnings.warn("Solution may be inaccurate.", UserWarning, stacklevel=1)
            x = ca.SX.sym("x")
            opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
            s = ca.nlpsol(
                "s", "ipopt", {"x": x, "f": ca.sqrt(x - 10)}, dict(opts, **{"ipopt.max_iter": 2})
            )
            s(x0=5)
            sys.stderr.write("radopt: error: kept\n")
    finally:
        restore()
    err = capsys.readouterr().err
    assert err == "radopt: error: kept\n", err
    msgs = [r.getMessage() for r in caplog.records if r.name == "radopt"]
    assert any("Solution may be inaccurate" in m for m in msgs)
    assert any(m.startswith("casadi:") and "NaN detected" in m for m in msgs), msgs


# -- 8: no heavy backend on the allocate path ------------------------------------------------------


def test_allocate_does_not_import_cvxpy_or_scipy_stats():
    code = (
        "import sys\n"
        "from radopt.cli import main\n"
        "rc = main(['allocate', '--torque=0,0,2e-8', '--json'])\n"
        "assert rc == 0, rc\n"
        "print(sorted(m for m in ('cvxpy', 'scipy.stats') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"
