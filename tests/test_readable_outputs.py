"""Plots, tables and files a person reads (issue 14, "Plots and tables a person reads"):
closed_loop.png and the steady-state summary, the compare-controllers overlay, plan CSVs with
units, the documented thermal time constants and SRP torque, the mpc progress bar."""

from __future__ import annotations

import csv
import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from radopt.cli import main
from radopt.spacecraft.loader import PROBLEMS_DIR

ROOT = Path(__file__).parent.parent
RPM = 2 * np.pi / 60


def _scenario(name, duration_s, estimator="truth"):
    from radopt.mpc.scenario import load_scenario

    return load_scenario(PROBLEMS_DIR / f"{name}.toml", duration_s=duration_s, estimator=estimator)


def _texts(fig) -> list[str]:
    """Every text drawn on the figure (title, axis labels, text boxes, legends)."""
    return [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]


def _axis(fig, ylabel_part: str):
    (ax,) = [a for a in fig.axes if ylabel_part in a.get_ylabel()]
    return ax


# --- 1: closed_loop.png and the steady-state summary ---------------------------------------


def test_summary_has_steady_state_figures_beside_the_whole_window():
    from radopt.mpc.runner import run_closed_loop

    sc = _scenario("hold_srp", 40.0)
    run = run_closed_loop(sc, "pd", progress=False)
    s = run.summary
    t, p = run.t_s, run.pointing_arcsec
    # the whole-window keys are unchanged
    assert s["pointing_rms_arcsec"] == pytest.approx(np.sqrt(np.mean(p**2)), rel=1e-12)
    assert s["pointing_max_arcsec"] == pytest.approx(p.max(), rel=1e-12)
    # steady state: the last half of the hold window [0, 40] s
    assert s["steady_window_s"] == [20.0, 40.0]
    ps = p[t >= 20.0]
    assert s["steady_pointing_rms_arcsec"] == pytest.approx(np.sqrt(np.mean(ps**2)), rel=1e-12)
    assert s["steady_pointing_max_arcsec"] == pytest.approx(ps.max(), rel=1e-12)
    # the hold starts with a transient: the steady state is tighter than the whole window
    assert s["steady_pointing_rms_arcsec"] < s["pointing_rms_arcsec"]
    assert s["pointing_kind"] == "attitude"
    # rate error of a hold: |w|
    w = sc.model.layout.rate_radps(run.x)
    assert s["rate_error_max_radps"] == pytest.approx(np.linalg.norm(w, axis=1).max(), rel=1e-12)


def test_summarize_log_gives_the_same_steady_figures(tmp_path):
    from radopt.mpc.runner import run_closed_loop, summarize_log

    run = run_closed_loop(_scenario("hold_srp", 10.0), "pd", tmp_path, progress=False)
    s = summarize_log(tmp_path / "log.jsonl")
    assert s["steady_window_s"] == run.summary["steady_window_s"] == [5.0, 10.0]
    for k in ("steady_pointing_rms_arcsec", "steady_pointing_max_arcsec"):
        assert s[k] == pytest.approx(run.summary[k], rel=1e-12)


def test_closed_loop_figure_title_units_log_power_and_nothing_clipped():
    from radopt.mpc.plots import run_figure
    from radopt.mpc.runner import run_closed_loop

    sc = _scenario("hold_srp", 20.0)
    run = run_closed_loop(sc, "pd", progress=False)
    # errors far below the old 1e-5 arcsec floor must be drawn as they are, not clipped
    run.pointing_arcsec = run.pointing_arcsec * 1e-6
    fig = run_figure(run, sc)
    texts = _texts(fig)
    assert fig.get_suptitle() == "hold_srp: controller pd, estimator truth"
    ax = _axis(fig, "pointing error [arcsec]")
    assert ax.get_yscale() == "log"
    y = ax.get_lines()[0].get_ydata()
    p = run.pointing_arcsec
    np.testing.assert_array_equal(y[p > 0], p[p > 0])
    assert np.nanmin(y) < 1e-6
    # the sample at t = 0 (error exactly 0) cannot be drawn on a log axis: it is said so
    assert any("1 sample(s) <= 0 not drawn" in t for t in texts)
    # the PD hold needs ~1e-4 mW against a 50 mW limit: log axis, in mW
    assert run.power_W.max() * 1e3 < 0.1 * 50.0
    ax = _axis(fig, "TED power [mW]")
    assert ax.get_yscale() == "log"
    # units in every text box: each number of the summary box is followed by its unit
    (box,) = [t for t in texts if t.startswith(f"{run.summary['steps']} steps")]
    for m in re.finditer(
        r"(RMS|max|median|peak power|max \|ΔT\|) ([-+0-9.e]+|n/a)( [^\s,;]+)?", box
    ):
        assert m.group(3) and m.group(3).strip() in ("arcsec", "rad/s", "ms", "mW", "K"), m[0]


def test_spin_scenario_says_spin_axis_error_and_adds_a_rate_error_panel(tmp_path):
    from radopt.mpc.plots import run_figure
    from radopt.mpc.runner import run_closed_loop

    sc = _scenario("spinup_hold", 30.0)
    run = run_closed_loop(sc, "pd", tmp_path, progress=False)
    s = run.summary
    assert s["pointing_kind"] == "spin-axis"
    w = sc.model.layout.rate_radps(run.x)
    err = np.linalg.norm(w - np.array([0.0, 0.0, 1.0 * RPM]), axis=1)  # spin at 1 RPM about z
    assert s["rate_error_rms_radps"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
    assert s["steady_rate_error_rms_radps"] == pytest.approx(
        np.sqrt(np.mean(err[run.t_s >= 15.0] ** 2)), rel=1e-9
    )
    assert s["final_rate_error_radps"] == pytest.approx(err[-1], rel=1e-9)
    fig = run_figure(run, sc)
    assert _axis(fig, "spin-axis error [arcsec]").get_yscale() == "log"
    rate = _axis(fig, "rate error [rad/s]")
    np.testing.assert_allclose(rate.get_lines()[0].get_ydata(), err, rtol=1e-9)
    assert not any("pointing error" in a.get_ylabel() for a in fig.axes)
    assert (tmp_path / "closed_loop.png").stat().st_size > 0


# --- 2: compare-controllers overlay ----------------------------------------------------------


@pytest.mark.parametrize("with_out", [False, True], ids=["default-folder", "--out"])
def test_compare_controllers_writes_an_overlay_figure(tmp_path, monkeypatch, capsys, with_out):
    monkeypatch.chdir(tmp_path)
    argv = ["compare-controllers", "hold_srp", "--duration", "3", "--estimator", "truth"]
    out = tmp_path / "cmp" if with_out else tmp_path / "results" / "hold_srp_compare"
    if with_out:
        argv += ["--out", str(out)]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    fig_path = out / "compare_controllers.png"
    assert Path(d["figure"]).resolve() == fig_path.resolve()
    assert fig_path.stat().st_size > 0
    for c in ("full", "torque", "pd"):
        assert (out / c / "summary.json").exists()


def test_compare_figure_has_one_line_per_controller_on_one_axes():
    from radopt.mpc.plots import compare_figure
    from radopt.mpc.runner import run_closed_loop

    sc = _scenario("hold_srp", 3.0)
    runs = {c: run_closed_loop(sc, c, progress=False) for c in ("torque", "pd")}
    fig = compare_figure(runs, sc)
    (ax,) = fig.axes
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert [lab.split(":")[0] for lab in labels] == ["torque", "pd"]
    assert ax.get_ylabel() == "pointing error [arcsec]" and ax.get_xlabel() == "time [s]"
    for ln, r in zip(ax.get_lines(), runs.values(), strict=True):
        p = r.pointing_arcsec
        np.testing.assert_array_equal(ln.get_ydata()[p > 0], p[p > 0])


# --- 3: plan CSVs with units and sensible precision ------------------------------------------

UNIT = re.compile(
    r"^(t_s|q_[wxyz]|[wT]\w*_(radps|K)|tau_[xyz]_Nm|dT_\d\d_K|power_W|I[ab]?_\d\d_A)$"
)


def _read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _significant_digits(field: str) -> int:
    mant = field.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mant)


def test_simulate_csvs_carry_units_and_nine_digits(tmp_path):
    assert main(["simulate", "open_loop_step", "--out", str(tmp_path), "--json"]) == 0
    cols, rows = _read_csv(tmp_path / "trajectory.csv")
    assert cols[:8] == ["t_s", "q_w", "q_x", "q_y", "q_z", "w_x_radps", "w_y_radps", "w_z_radps"]
    assert "dT_03_K" in cols and "power_W" in cols and "tau_z_Nm" in cols
    assert all(UNIT.match(c) for c in cols), [c for c in cols if not UNIT.match(c)]
    for row in rows[::50]:
        digits = [_significant_digits(v) for v in row]
        assert max(digits[1:5]) <= 12 and max(digits[5:]) <= 9, row
    tr = np.load(tmp_path / "trajectory.npz")
    k = len(rows) // 2
    i = cols.index("dT_03_K")
    assert float(rows[k][i]) == pytest.approx(tr["y_dT_K"][k, 3], rel=1e-8, abs=1e-15)
    cols, _ = _read_csv(tmp_path / "log.csv")
    assert cols[:2] == ["t_s", "q_w"] and "Ta_03_K" in cols and "Tb_23_K" in cols
    assert cols[-24:] == [f"I_{i:02d}_A" for i in range(24)]
    assert all(UNIT.match(c) for c in cols), [c for c in cols if not UNIT.match(c)]


def test_solve_plan_csv_carries_units_and_is_a_schedule(tmp_path):
    from radopt.dynamics.model import AttitudeModel
    from radopt.ocp import load_ocp, solve_ocp, write_outputs

    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    p = p.with_(model=AttitudeModel(p.spacecraft, actuator="ideal", srp=False), intervals=10)
    res = solve_ocp(p)
    write_outputs(p, res, tmp_path)
    cols, rows = _read_csv(tmp_path / "plan_controls.csv")
    assert cols == ["t_s", "tau_x_Nm", "tau_y_Nm", "tau_z_Nm"]
    assert max(_significant_digits(v) for row in rows for v in row) <= 9
    np.testing.assert_allclose(np.array(rows, dtype=float)[:, 1:], res.u, rtol=1e-8, atol=1e-20)
    cols, _ = _read_csv(tmp_path / "resim.csv")
    assert cols[:2] == ["t_s", "q_w"] and all(UNIT.match(c) for c in cols)
    # the library's own summary.json is traceable too (not only the CLI's): provenance and
    # the limits in force with their sources
    import json

    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["provenance"]["input_files"][0]["sha256"] and s["limits"]["dT_max_K"]["source"]


def test_thermal_control_columns():
    from radopt.dynamics.layout import ControlLayout, StateLayout

    assert ControlLayout(24).column_names()[3] == "I_03_A"
    assert ControlLayout(24, "ted").column_names()[24] == "Ib_00_A"
    assert StateLayout(24).column_names()[7 + 24 + 3] == "Tb_03_K"
    assert ControlLayout(120).column_names()[3] == "I_003_A"


# --- 5: documented thermal time constants and the hold_srp SRP torque -------------------------


def test_thermal_time_constants_from_the_model_match_the_docs():
    """Eigenvalues of the thermal Jacobian linearised at rest at the sink temperature."""
    import casadi as ca

    from radopt.dynamics.model import AttitudeModel
    from radopt.spacecraft.loader import load_spacecraft

    sc = load_spacecraft()
    m = AttitudeModel(sc)
    jac = ca.Function("j", [m._x, m._u, m._p], [ca.jacobian(m._xdot, m._x)])
    A = np.array(jac(m.initial_state(), np.zeros(m.nu), m.nominal_params().to_vector()))
    lay, n = m.layout, sc.n_pairs
    # the vanes couple only within their pair: the thermal block is block-diagonal by pair
    taus = {}
    for i, face in enumerate(sc.faces()):
        idx = [lay.T_a.start + i, lay.T_b.start + i]
        others = [j for j in range(lay.T.start, lay.T.stop) if j not in idx]
        assert np.all(A[np.ix_(idx, others)] == 0)
        ev = np.linalg.eigvals(A[np.ix_(idx, idx)])
        assert np.all(ev.real < 0) and np.all(ev.imag == 0)
        taus.setdefault("end" if "z" in face else "long", set()).add(
            tuple(np.round(np.sort(-1 / ev.real), 6))
        )
    assert len(taus["long"]) == len(taus["end"]) == 1 and n == 24
    (long_dT, long_cm), (end_dT, end_cm) = taus["long"].pop(), taus["end"].pop()
    doc = (ROOT / "docs" / "dynamics.md").read_text()
    assert "60-80 s" not in doc
    row_long = re.search(r"\| long faces [^|]*\| ([\d.]+) s \| ([\d.]+) s \|", doc)
    row_end = re.search(r"\| end faces [^|]*\| ([\d.]+) s \| ([\d.]+) s \|", doc)
    for (dT, cm), row in (((long_dT, long_cm), row_long), ((end_dT, end_cm), row_end)):
        assert float(row[1]) == pytest.approx(dT, rel=2e-3)
        assert float(row[2]) == pytest.approx(cm, rel=2e-3)
    # the figures: dT 46 s (long vanes), 29 s (end vanes); common mode 162 s
    assert round(long_dT) == 46 and round(end_dT) == 29 and round(long_cm) == 162


def test_hold_srp_comment_states_its_srp_torque():
    sc = _scenario("hold_srp", 1.0)
    p = sc.disturbances.params_at(sc.plant_params, 0.0)
    tau = sc.model.evaluate_outputs(sc.x0, np.zeros(sc.model.nu), p.to_vector())["srp_torque_Nm"]
    np.testing.assert_allclose(tau, [0.0, 1.21e-9, -8.85e-10], rtol=5e-3, atol=1e-14)
    line = next(
        ln for ln in (PROBLEMS_DIR / "hold_srp.toml").read_text().splitlines() if "sun_I" in ln
    )
    m = re.search(r"\(([^)]*)\) N m, \|tau\| ([\d.e+-]+) N m", line)
    assert m, line
    stated = np.array([float(v) for v in m[1].split(",")])
    np.testing.assert_allclose(stated, tau, rtol=5e-3, atol=1e-14)
    assert float(m[2]) == pytest.approx(np.linalg.norm(tau), rel=5e-3)


# --- 6: the mpc progress bar starts before the build and shows without a terminal size -------


def _drain(fd) -> str:
    os.set_blocking(fd, False)
    chunks = []
    while True:
        try:
            b = os.read(fd, 65536)
        except (BlockingIOError, OSError):
            break
        if not b:
            break
        chunks.append(b)
    return b"".join(chunks).decode(errors="replace")


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pty")
def test_progress_bar_precedes_the_build_and_shows_on_a_sizeless_terminal(monkeypatch):
    """The bar appeared only after the controller build, and not at all under `script` (a pty
    of 0 x 0, where tqdm draws nothing)."""
    import fcntl
    import pty
    import struct
    import termios

    import radopt.mpc.runner as runner

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 0, 0, 0, 0))  # like `script`
    stream = os.fdopen(slave, "w", buffering=1)
    monkeypatch.setattr(sys, "stderr", stream)
    seen = {}
    build = runner.make_supervisor

    def spy(*args, **kw):
        stream.flush()
        seen["before_build"] = _drain(master)
        return build(*args, **kw)

    monkeypatch.setattr(runner, "make_supervisor", spy)
    try:
        runner.run_closed_loop(_scenario("hold_srp", 3.0), "pd", progress=True)
        stream.flush()
        after = _drain(master)
    finally:
        stream.close()
        os.close(master)
    assert "hold_srp/pd: building controller" in seen["before_build"]
    assert "hold_srp/pd:" in after.replace("hold_srp/pd: building", "")
    assert "/3" in after  # the bar itself (steps done / 3)
