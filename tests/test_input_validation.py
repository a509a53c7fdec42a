"""Failure paths that hold: bad input is a one-line error naming file, key (or argument) and
value; nothing is truncated, clipped or replaced (project issue "Failure paths that hold").

Each test reproduces one reviewer finding and checks its fix. The numbered comments match the
issue's items: 1 silent truncation / replacement, 2 missing upper bounds, 3 messages that
name no file, 4 CLI arguments, 5 allocator edges.
"""

from __future__ import annotations

import io
import tomllib
import warnings

import numpy as np
import pytest

from radopt.cli import main
from radopt.config import TomlReader
from radopt.errors import InputError
from radopt.problems import PROBLEMS_DIR

SPACECRAFT = PROBLEMS_DIR / "spacecraft" / "cubesat_3u.toml"


def edited(tmp_path, shipped: str, old: str | None, new: str = "", name: str | None = None):
    """A copy of a shipped file with `old` replaced by `new` (appended if old is None), next to
    a copy of the spacecraft, so relative references still resolve."""
    src = SPACECRAFT if shipped == "cubesat_3u" else PROBLEMS_DIR / f"{shipped}.toml"
    text = src.read_text()
    if old is None:
        text += "\n" + new + "\n"
    else:
        assert old in text, old
        text = text.replace(old, new, 1)
    (tmp_path / "spacecraft").mkdir(exist_ok=True)
    (tmp_path / "spacecraft" / "cubesat_3u.toml").write_text(SPACECRAFT.read_text())
    f = tmp_path / (name or src.name)
    f.write_text(text)
    return f


def load_any(path):
    """Load a problem file with the loader of its kind."""
    from radopt.dynamics.open_loop import load_open_loop
    from radopt.mpc.scenario import load_scenario
    from radopt.ocp import load_ocp
    from radopt.spacecraft.loader import load_spacecraft

    data = tomllib.loads(path.read_text())
    if "problem" not in data:
        return load_spacecraft(path)
    if "maneuver" in data:
        return load_ocp(path)
    if "phases" in data:
        return load_scenario(path)
    return load_open_loop(path)


def expect_error(path, *parts: str) -> str:
    """Loading `path` raises one InputError line naming the file and every one of `parts`."""
    with pytest.raises(InputError) as ei:
        load_any(path)
    msg = str(ei.value)
    assert "\n" not in msg, msg
    assert msg.startswith(path.name + ":"), msg
    for p in parts:
        assert p in msg, (p, msg)
    return msg


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


# --- 1: floats truncated, windows and bands replaced, unknown keys ignored -----------------------


def test_integer_reader_accepts_only_whole_numbers():
    r = TomlReader(
        "f.toml", {"a": 3, "b": 3.0, "c": 2.7, "d": True, "e": "3", "f": float("nan"), "g": 1e300}
    )
    assert r.integer("a") == 3 and isinstance(r.integer("a"), int)
    assert r.integer("b") == 3  # exactly integral floats are accepted (documented)
    for key, what in [("c", "2.7"), ("d", "True"), ("e", "'3'"), ("f", "nan")]:
        with pytest.raises(
            InputError, match=rf"^f\.toml: {key}: expected a whole number, got {what}$"
        ):
            r.integer(key)
    with pytest.raises(InputError, match=r"^f\.toml: g: must be <= 1000, got 1e\+300$"):
        r.integer("g", hi=1000)
    assert r.integer("missing", 7) == 7


def test_booleans_are_not_numbers():
    r = TomlReader("f.toml", {"x": True, "v": [True, 0.0, 1.0], "s": ["1", "2", "3"]})
    with pytest.raises(InputError, match="x: expected a number, got True"):
        r.number("x")
    with pytest.raises(InputError, match=r"v: expected 3 numbers, got \[True, 0.0, 1.0\]"):
        r.vector("v", 3)
    with pytest.raises(InputError, match="s: expected 3 numbers"):
        r.vector("s", 3)


def test_fractional_nmpc_horizon_is_an_error(tmp_path):
    """Reviewer: `[nmpc] horizon = 2.7` ran with horizon 2."""
    f = edited(tmp_path, "hold_srp", "[nmpc]\nhorizon = 10", "[nmpc]\nhorizon = 2.7")
    expect_error(f, "nmpc.horizon", "whole number", "2.7")


def test_fractional_failure_pair_is_an_error(tmp_path):
    """Reviewer: a failure of pair 3.7 failed pair 3."""
    f = edited(tmp_path, "hold_srp", None, "[[failures]]\nt_s = 10.0\npair = 3.7")
    expect_error(f, "failures[0].pair", "whole number", "3.7")


def test_fractional_ocp_intervals_is_an_error(tmp_path):
    """Reviewer: `intervals = 2.9` solved with 2 intervals and reported "solved"."""
    f = edited(tmp_path, "slew_90deg", "intervals = 30", "intervals = 2.9")
    expect_error(f, "grid.intervals", "whole number", "2.9")
    f = edited(tmp_path, "slew_90deg", "intervals = 30", "intervals = 30.0")
    assert load_any(f).grid.intervals == 30  # exactly integral: accepted


@pytest.mark.parametrize(
    "window", ["[600.0, 300.0]", "[0.0, 2000.0]", "[-5.0, 100.0]", "[300.0, 300.0]"]
)
def test_bad_hold_window_is_an_error_not_the_whole_run(tmp_path, window):
    """Reviewer: a reversed or out-of-run hold_window_s was replaced by the whole run."""
    f = edited(
        tmp_path, "slew_settle", "hold_window_s = [300.0, 600.0]", f"hold_window_s = {window}"
    )
    expect_error(f, "problem.hold_window_s")


def test_shortened_run_keeps_the_part_of_the_window_it_covers(tmp_path):
    from radopt.mpc.scenario import load_scenario

    sc = load_scenario(PROBLEMS_DIR / "slew_settle.toml", duration_s=400.0)
    assert sc.hold_window_s == (300.0, 400.0)


def test_reversed_knudsen_band_in_scenario_is_an_error(tmp_path):
    """Reviewer: `[limits] knudsen = [10.0, 0.001]` was accepted in scenarios."""
    f = edited(tmp_path, "hold_srp", "[limits]\n", "[limits]\nknudsen = [10.0, 0.001]\n")
    expect_error(f, "limits.knudsen", "low < high")


def test_huge_delay_steps_hits_a_ceiling(tmp_path):
    """Reviewer: `delay_steps = 1e300` was accepted."""
    from radopt.mpc.scenario import load_scenario

    f = edited(
        tmp_path, "slew_settle", "[estimator]\n", "[sensors]\ndelay_steps = 1e300\n\n[estimator]\n"
    )
    with pytest.raises(InputError) as ei:
        load_scenario(f, estimator="truth")  # the truth sensing's key: read, range-checked
    assert str(ei.value) == "slew_settle.toml: sensors.delay_steps: must be <= 1000, got 1e+300"
    expect_error(f, "sensors.delay_steps", "1e+300")  # with the file's estimator too


@pytest.mark.parametrize(
    "argv",
    [
        ["mpc", "hold_srp", "--out", ""],
        ["simulate", "open_loop_step", "--out", " "],
        ["solve", "slew_90deg", "--out", ""],
        ["compare-controllers", "hold_srp", "--out", ""],
        ["paper", "figures", "--out", ""],
    ],
)
def test_empty_out_is_an_error_naming_out(capsys, argv):
    """Reviewer: `--out ''` silently wrote to the default results/<name>."""
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "--out" in err and "expected a folder path" in err, err


@pytest.mark.parametrize(
    "old, new, parts",
    [
        ("actuator = ", "actuater = ", ("problem.actuater", "unknown key")),
        ("value = 0.02", "valu = 0.02", ("schedule[0].valu", "unknown key")),
        ("channels = [0, 1]", "channels = [true]", ("schedule[0].channels", "[True]")),
        ("channels = [0, 1]", "channels = [0, 0]", ("schedule[0].channels", "twice")),
        ("channels = [0, 1]", "channels = []", ("schedule[0].channels", "non-empty")),
        ("t_s = 300.0", "t_s = 300.5", ("schedule[1].t_s", "multiple of dt_s")),
        ("t_s = 300.0", "t_s = 600.0", ("schedule[1].t_s", "after the end")),
        ("t_s = 300.0", "t_s = 0.0", ("schedule", "same time")),
        ("duration_s = 600.0", "duration_s = 600.5", ("problem.duration_s", "whole number")),
    ],
)
def test_open_loop_file_mistakes_are_errors(tmp_path, old, new, parts):
    """Reviewer: unknown keys in open-loop files (`actuater`, `valu`, `channels = [true]`) were
    ignored; times off the step grid were rounded."""
    f = edited(tmp_path, "open_loop_step", old, new)
    expect_error(f, *parts)


# --- 2: upper bounds and resource ceilings -------------------------------------------------------


@pytest.mark.parametrize(
    "shipped, old, new, parts",
    [
        # dt_s = 1e-9 asked for 2 TiB
        ("hold_srp", "dt_s = 1.0", "dt_s = 1e-9", ("problem.dt_s", "must be >= 0.001")),
        ("hold_srp", "duration_s = 1200.0", "duration_s = 1e6", ("problem.duration_s", "ceiling")),
        ("open_loop_step", "dt_s = 1.0", "dt_s = 1e-9", ("problem.dt_s", "must be >= 0.001")),
        ("hold_srp", "[nmpc]\nhorizon = 10", "[nmpc]\nhorizon = 1e9", ("nmpc.horizon", "<= 200")),
        ("slew_90deg", "intervals = 30", "intervals = 1e7", ("grid.intervals", "<= 1000")),
        (
            "slew_90deg",
            "max_iter = 1000",
            "max_iter = 1000\nprint_level = 12",
            ("solver.print_level",),
        ),
        # 1000 A on a 2.8 A TED was simulated without a word
        (
            "open_loop_step",
            "value = 0.02",
            "value = 1000.0",
            ("schedule[0].value", "current_max_A"),
        ),
        (
            "cubesat_3u",
            "inertia_kgm2 = [[0.04198, 0.0, 0.0], [0.0, 0.04198, 0.0], [0.0, 0.0, 0.006667]]",
            "inertia_kgm2 = [1e300, 1e300, 1e300]",
            ("spacecraft.inertia_kgm2", "1e+300"),
        ),
        (
            "cubesat_3u",
            "inertia_kgm2 = [[0.04198, 0.0, 0.0], [0.0, 0.04198, 0.0], [0.0, 0.0, 0.006667]]",
            "inertia_kgm2 = [1e-300, 1e-300, 1e-300]",
            ("spacecraft.inertia_kgm2", ">= 1e-06"),
        ),
        ("cubesat_3u", "gap_m = 0.001", "gap_m = 1e-300", ("vane.gap_m", "must be >= 1e-06")),
        ("cubesat_3u", "dT_max_K = 2.0", "dT_max_K = 1e300", ("limits.dT_max_K", "must be <= 50")),
    ],
)
def test_upper_bounds_and_ceilings(tmp_path, shipped, old, new, parts):
    f = edited(tmp_path, shipped, old, new)
    expect_error(f, *parts)


def test_current_limit_above_the_ted_rating_is_an_error(tmp_path):
    f = edited(tmp_path, "hold_srp", "[limits]\n", "[limits]\ncurrent_max_A = 5.0\n")
    expect_error(f, "limits.current_max_A", "rating 2.8 A")


def test_every_key_table_entry_is_complete():
    """Each numeric key has a range, each key a meaning (one table per loader)."""
    from radopt.config import Key
    from radopt.dynamics.open_loop import KEYS as OPEN_LOOP
    from radopt.mpc.scenario import scenario_keys
    from radopt.ocp.problem import KEYS as OCP
    from radopt.scenario import KEYS as SHARED
    from radopt.spacecraft.loader import KEYS as SPACECRAFT

    # bounded per channel by the TED rating; a fault's value: per fault kind (radopt.fdir.faults)
    unbounded = {"schedule.value", "schedule.values", "faults.value"}
    for table in (SPACECRAFT, SHARED, OCP, scenario_keys(), OPEN_LOOP):
        for name, k in table.items():
            assert isinstance(k, Key) and k.meaning, name
            if k.kind in ("number", "integer", "vector") and name not in unbounded:
                assert k.lo is not None and k.hi is not None, name
                assert k.lo <= k.hi, name
            if k.kind == "vector" and name not in unbounded:
                assert k.n or name in VARIABLE_LENGTH, name


VARIABLE_LENGTH = {"pointing.windows_s"}
"""Vector keys of any length (1 to 100 numbers)."""


def test_keys_doc_is_current():
    """docs/keys.md is what docs/make_keys.py writes from the key tables."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "make_keys.py"
    spec = importlib.util.spec_from_file_location("make_keys", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.OUT.read_text() == mod.render(), "run `python docs/make_keys.py`"


# --- 3: messages that name no file ---------------------------------------------------------------


@pytest.mark.parametrize(
    "content",
    [
        b"\x00\x01\x02\xff\xfe binary",
        "[problem]\nname = 'x'\n".encode("utf-16"),
    ],
    ids=["binary", "utf16"],
)
@pytest.mark.parametrize("cmd", ["solve", "mpc", "simulate", "geometry"])
def test_non_utf8_file_names_the_file(tmp_path, capsys, content, cmd):
    """Reviewer: binary and UTF-16 files gave "'utf-8' codec can't decode ..."."""
    f = tmp_path / "bad.toml"
    f.write_bytes(content)
    argv = ["geometry", "--spacecraft", str(f)] if cmd == "geometry" else [cmd, str(f)]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2 and out == ""
    assert err == "radopt: error: bad.toml: not a UTF-8 TOML file\n", err


def test_nan_inertia_names_key_and_value(tmp_path):
    """Reviewer: NaN in the inertia gave "got shape (3, 3)"."""
    f = edited(
        tmp_path,
        "cubesat_3u",
        "[0.0, 0.04198, 0.0]",
        "[0.0, nan, 0.0]",
    )
    expect_error(f, "spacecraft.inertia_kgm2", "must be finite", "nan")


@pytest.mark.parametrize("axis", ["[0.0, 0.0, 0.0]", "[1e-200, 0.0, 0.0]", "[1e200, 1e200, 0.0]"])
def test_degenerate_slew_axis_names_file_and_key_without_warnings(tmp_path, axis):
    """Reviewer: a zero slew axis gave a NaN warning and a message without the file."""
    f = edited(tmp_path, "slew_90deg", "axis = [1.0, 0.0, 0.0]", f"axis = {axis}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        expect_error(f, "maneuver.axis")


def test_tiny_sink_temperature_is_range_checked_at_load(tmp_path):
    """Reviewer: `sink_temperature_K = 1e-3` loaded, then allocation said "min discriminant
    -1.22 < 0"."""
    f = edited(tmp_path, "cubesat_3u", "sink_temperature_K = 293.15", "sink_temperature_K = 1e-3")
    expect_error(f, "thermal.sink_temperature_K", "must be >= 100", "0.001")


def test_teds_that_cannot_hold_dT_max_fail_at_load(tmp_path):
    f = edited(tmp_path, "cubesat_3u", "sink_temperature_K = 293.15", "sink_temperature_K = 100.0")
    load_any(f)  # 2 K at 100 K: fine
    text = f.read_text().replace("dT_max_K = 2.0", "dT_max_K = 20.0")
    f.write_text(text)
    expect_error(f, "limits.dT_max_K", "cannot hold 20 K at the sink temperature 100 K")


def test_broken_pipe_ends_quietly(monkeypatch, capsys):
    """Reviewer: `radopt ... | head` ended in "radopt: error: [Errno 32] Broken pipe", exit 1."""

    class ClosedPipe(io.StringIO):
        def write(self, s):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("sys.stdout", ClosedPipe())
    rc = main(["problems", "list"])
    err = capsys.readouterr().err
    assert rc == 0 and err == ""


# --- 4: CLI arguments ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, text",
    [
        (["bench", "mpc", "--steps", "0"], "--steps: must be in 2..10000, got 0"),  # was "nan ms"
        (["bench", "mpc", "--steps", "-1"], "--steps: must be in 2..10000, got -1"),  # IndexError
        (["bench", "mpc", "--ipopt-steps", "1.5"], "--ipopt-steps: expected an integer"),
        (["allocators", "compare", "--methods", "nope"], "--methods: unknown allocation method"),
        (
            ["allocators", "compare", "--methods", "pinv-clip"],
            "--methods: 'pinv-clip' has no exact",
        ),
        (["allocators", "compare", "--n", "1e9"], "--n: expected an integer"),
        (["allocators", "compare", "--seed", "-3"], "--seed: must be in 0..4294967295"),
        (["geometry", "--plot", "x.txt"], "--plot: expected an image file"),
        (["allocate", "--torque=1e308,0,0"], "--torque: tau_Nm [1e+308, 0.0, 0.0] is absurd"),
        (["paper", "table1", "--temperature", "0"], "--temperature: must be in [1, 5000] K"),
    ],
)
def test_bad_cli_arguments_are_one_line_errors(capsys, argv, text):
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2 and out == "", (rc, out)
    assert err.count("\n") == 1 and text in err, err


# --- 5: allocator edges --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def alloc_problem():
    import radopt
    from radopt.allocation import problem_from_spacecraft

    return problem_from_spacecraft(radopt.load_spacecraft(None))


def test_exact_methods_hold_from_tiny_to_saturating_torques(alloc_problem):
    """200 torques, magnitudes log-uniform in [1e-15, 1e-3] N m, random directions, solved in
    one sequence per method (warm starts on): every exact method is never worse than the clipped
    pseudo-inverse beyond 1e-9 and agrees with the default method.

    "Relative" is to the objective's scale J(0) = |b|^2 (the cost of commanding nothing, b the
    scaled target): OSQP answered "optimal" with J = J(0) (zero torque) below 1e-12 N m, 5 %
    worse than pinv-clip; Clarabel's absolute gap tolerance (1e-10) bounds what it can match.
    """
    from radopt.allocation import DEFAULT_METHOD, exact_methods, make_allocator

    rng = np.random.default_rng(7)
    n = 200
    mags = 10.0 ** rng.uniform(-15.0, -3.0, n)
    d = rng.normal(size=(n, 3))
    taus = d / np.linalg.norm(d, axis=1, keepdims=True) * mags[:, None]
    names = [m for m in exact_methods()] + ["pinv-clip"]
    J, U = {}, {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cvxpy's "may be inaccurate"
        for m in names:
            a = make_allocator(alloc_problem, m)
            res = [a.solve(t) for t in taus]
            assert all(r.ok for r in res), (m, [r.message for r in res if not r.ok][:3])
            J[m] = np.array([r.objective for r in res])
            U[m] = np.array([r.torque_Nm for r in res])
    sp = make_allocator(alloc_problem, "pinv-clip").sp
    J0 = np.array([np.sum(sp.rhs(t) ** 2) for t in taus])
    ref = DEFAULT_METHOD
    for m in exact_methods():
        worse = (J[m] - J["pinv-clip"]) / J0
        assert worse.max() <= 1e-9, (m, worse.max(), mags[np.argmax(worse)])
        diff = np.abs(J[m] - J[ref]) / J0
        assert diff.max() <= 1e-9, (m, diff.max(), mags[np.argmax(diff)])
        # achieved torques agree with the default method's to 1e-4 of the request
        dtau = np.linalg.norm(U[m] - U[ref], axis=1) / mags
        assert dtau.max() <= 1e-4, (m, dtau.max(), mags[np.argmax(dtau)])


def test_tiny_torques_are_met_by_every_method(alloc_problem):
    """Reviewer: `direct` returned zero below 1e-14 N m; OSQP met tiny torques poorly."""
    from radopt.allocation import available_methods, make_allocator

    tau = np.array([1.0, -2.0, 0.5]) / np.sqrt(5.25)
    mags = (1e-16, 1e-15, 1e-14, 1e-12, 1e-9)
    ref = make_allocator(alloc_problem, "active-set")
    # the u-regularisation leaves a relative torque error of about u_weight^2 = 1e-6
    ref_err = [ref.solve(tau * mag).torque_error_Nm for mag in mags]
    assert max(e / m for e, m in zip(ref_err, mags, strict=True)) < 1e-5
    for m in available_methods():
        if m == "cvxpy-SCS":  # first order, approximate by design
            continue
        a = make_allocator(alloc_problem, m)
        for mag, e_ref in zip(mags, ref_err, strict=True):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = a.solve(tau * mag)
            assert r.attainable and r.torque_error_Nm <= 1.01 * e_ref + 1e-9 * mag, (
                m,
                mag,
                r.torque_error_Nm,
                e_ref,
            )


def test_direction_error_is_undefined_for_zero_torque(alloc_problem, capsys):
    """Reviewer: "direction error 0.000 deg" was printed for zero achieved torque."""
    from radopt.allocation import make_allocator

    prob = alloc_problem.with_failed(range(23))  # one pair left: no torque about its axis
    r = make_allocator(prob).solve([0.0, 0.0, 0.0])
    assert r.direction_error_rad is None and r.to_dict()["direction_error_rad"] is None
    rc, out, _ = run_cli(capsys, "allocate", "--torque=0,0,0", "--json")
    assert rc == 0 and '"direction_error_rad": null' in out


def test_absurd_torque_is_an_error_not_inf(alloc_problem):
    """Reviewer: `--torque=1e308,...` printed "torque error inf" and "attainable: True"."""
    from radopt.allocation import make_allocator

    a = make_allocator(alloc_problem)
    with pytest.raises(InputError, match="is absurd"):
        a.solve([1e308, 1e308, 0.0])
    assert a.solve([1.0, 0.0, 0.0]).attainable is False  # large but sane: saturates


def test_clarabel_falls_back_to_a_cold_solve(alloc_problem, monkeypatch):
    """Reviewer: Clarabel failed once warm-started where a fresh solve succeeded."""
    pytest.importorskip("clarabel")
    from radopt.allocation import make_allocator

    a = make_allocator(alloc_problem, "clarabel")
    tau = np.array([2e-5, -1e-5, 5e-6])  # beyond the small-request shortcut: Clarabel solves
    good = a.solve(tau)
    assert good.ok and good.iterations > 0

    class Failed:
        status, x, iterations = "NumericalError", [0.0] * a.sp.m, 3

    class BrokenWarmSolver:
        def update(self, **kw):
            pass

        def solve(self):
            return Failed()

    a.solver = BrokenWarmSolver()  # the warm solver now fails
    again = a.solve(tau)
    assert again.status.value == "optimal" and again.iterations > 0
    np.testing.assert_allclose(again.u_K, good.u_K, atol=1e-6)


def test_clarabel_keeps_an_almost_solved_answer(alloc_problem):
    """An updated solver's "AlmostSolved" (usable, inaccurate) is kept: no rebuild from scratch."""
    pytest.importorskip("clarabel")
    from radopt.allocation import make_allocator

    a = make_allocator(alloc_problem, "clarabel")
    tau = np.array([2e-5, -1e-5, 5e-6])
    good = a.solve(tau)

    class Almost:
        status, x, iterations = "AlmostSolved", list(good.u_K[a.sp.free] / a.sp.scale_K), 30

    class AlmostWarmSolver:
        def update(self, **kw):
            pass

        def solve(self):
            return Almost()

    warm = AlmostWarmSolver()
    a.solver = warm
    again = a.solve(tau)
    assert a.solver is warm  # not rebuilt
    assert again.status.value == "inaccurate" and again.ok and "AlmostSolved" in again.message
    np.testing.assert_allclose(again.u_K, good.u_K, atol=1e-12)
