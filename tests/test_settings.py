"""Settings declared once (radopt.settings): one field declares a key's reading, checks, docs,
dispersion and read-back; a settings object built in code fails as a file does."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import radopt.mpc.scenario as mpc_scenario
from radopt.campaign import apply as A
from radopt.campaign import keys as K
from radopt.campaign import load_campaign
from radopt.errors import InputError
from radopt.mpc.scenario import load_scenario, settings_of, settings_tables
from radopt.mpc.settings import NmpcSettings
from radopt.problems import resolve_problem
from radopt.settings import setting
from radopt.units import ARCSEC_RAD

ROOT = Path(__file__).resolve().parents[1]
HOLD = resolve_problem("hold_srp")


def _make_keys():
    spec = importlib.util.spec_from_file_location("make_keys", ROOT / "docs" / "make_keys.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@dataclass(frozen=True)
class _WithNewWeight(NmpcSettings):
    """NmpcSettings and one more scalar: the one line a new [nmpc] setting takes."""

    w_new: float = setting(0.5, "a weight added by the test", "1", lo=0.0, hi=10.0)


@pytest.fixture
def new_setting(monkeypatch):
    """The loader, the docs and the campaign see _WithNewWeight in NmpcSettings' place."""
    K._base.cache_clear()
    monkeypatch.setattr(mpc_scenario, "NmpcSettings", _WithNewWeight)
    yield
    K._base.cache_clear()


def test_a_new_nmpc_setting_is_parsed_validated_documented_and_dispersible(new_setting, tmp_path):
    # parsed: the file's value reaches the scenario's settings
    sc = load_scenario(HOLD, duration_s=10.0, overrides={"nmpc.w_new": 2.5})
    assert type(sc.nmpc) is _WithNewWeight and sc.nmpc.w_new == 2.5
    assert load_scenario(HOLD, duration_s=10.0).nmpc.w_new == 0.5  # absent: the default
    # validated: from a file and from code, the same one-line error naming the key
    with pytest.raises(InputError) as file_err:
        load_scenario(HOLD, overrides={"nmpc.w_new": 11.0})
    with pytest.raises(InputError) as code_err:
        _WithNewWeight(w_new=11.0)
    assert str(file_err.value) == "hold_srp.toml: nmpc.w_new: must be <= 10, got 11.0"
    assert str(code_err.value) == "nmpc.w_new: must be <= 10, got 11.0"
    # documented: docs/make_keys.py renders its row
    row = "| `nmpc.w_new` | [0, 10] | 1 | 0.5 | a weight added by the test |"
    assert row in _make_keys().render()
    # dispersible: a campaign draws it, the run flies it, the table reads it back
    assert K.dispersible_keys()["nmpc.w_new"] is None
    camp = tmp_path / "c.toml"
    camp.write_text(
        '[campaign]\nscenario = "hold_srp"\ncontroller = "full"\nruns = 2\nseed = 3\n'
        'duration_s = 5.0\n\n[[dispersions]]\nkey = "nmpc.w_new"\ndist = "uniform"\n'
        "low = 1.0\nhigh = 2.0\n"
    )
    spec = load_campaign(camp)
    run = A.scenario_for_run(spec, 1)
    drawn = A.applied_value(spec, run, "nmpc.w_new")
    assert 1.0 <= drawn <= 2.0 and run.nmpc.w_new == drawn
    assert A.applied_columns(spec, run) == {"nmpc.w_new": drawn}


def test_without_the_declaration_the_key_is_unknown():
    with pytest.raises(InputError, match="nmpc.w_new: unknown key"):
        load_scenario(HOLD, overrides={"nmpc.w_new": 2.5})


def _past_the_edge(key):
    """An out-of-range value of a numeric key (in the key's unit), or None if unbounded."""
    if key.hi is not None:
        return int(key.hi) + 1 if key.kind == "integer" else 2.0 * key.hi + 1.0
    if key.lo is not None:
        return int(key.lo) - 1 if key.kind == "integer" else key.lo - 1.0
    return None


def _every_bounded_file_setting():
    out = []
    for table in settings_tables():
        for f, d in table.declared():
            if d.toml is not None and d.key.kind in ("number", "integer"):
                out.append((table, f.name, d))
    return out


@pytest.mark.parametrize(
    "table, field, decl",
    _every_bounded_file_setting(),
    ids=lambda v: getattr(v, "toml", None) or getattr(v, "TABLE", None) or str(v),
)
def test_out_of_range_from_code_fails_as_from_a_file(table, field, decl):
    """Every bounded file setting: past its edge in the file and in code, the same error
    (the file's message is the code's with the file name in front)."""
    bad = _past_the_edge(decl.key)
    name = f"{table.TABLE}.{decl.toml}"
    with pytest.raises(InputError) as file_err:
        load_scenario(HOLD, duration_s=10.0, overrides={name: bad})
    si = bad * decl.to_si if decl.key.kind == "number" else bad
    with pytest.raises(InputError) as code_err:
        table(**{field: si})
    f_msg, c_msg = str(file_err.value), str(code_err.value)
    assert f_msg.startswith(f"hold_srp.toml: {name}: must be ")
    assert c_msg.startswith(f"{name}: must be ")
    # the same reason; the value shown may differ in its last digit after the unit round trip
    assert f_msg.split(", got ")[0] == "hold_srp.toml: " + c_msg.split(", got ")[0]
    assert float(c_msg.split(", got ")[1]) == pytest.approx(float(bad), rel=1e-12)


def test_nmpc_horizon_zero_in_code_is_the_files_error():
    with pytest.raises(InputError) as file_err:
        load_scenario(HOLD, overrides={"nmpc.horizon": 0})
    with pytest.raises(InputError) as code_err:
        NmpcSettings(horizon=0)
    assert str(code_err.value) == "nmpc.horizon: must be >= 2, got 0"
    assert str(file_err.value) == "hold_srp.toml: " + str(code_err.value)


@pytest.mark.parametrize(
    "bad, needle",
    [
        ({"horizon": 2.5}, "nmpc.horizon: expected a whole number, got 2.5"),
        ({"codegen": 1}, "nmpc.codegen: expected true or false, got 1"),
        ({"w_rate": float("nan")}, "nmpc.w_rate: must be finite, got nan"),
        ({"knudsen": (1.0, 0.5)}, "NmpcSettings.knudsen: need low < high"),
        ({"dT_max_K": -1.0}, "NmpcSettings.dT_max_K: must be > 0 K, got -1.0"),
        ({"knudsen": (10, 1)}, "NmpcSettings.knudsen: need low < high"),  # ints too
        ({"knudsen": ()}, "NmpcSettings.knudsen: expected 2 numbers"),
    ],
)
def test_settings_built_in_code_check_themselves(bad, needle):
    with pytest.raises(InputError, match=None) as e:
        NmpcSettings(**bad)
    assert needle in str(e.value)


def _another_value(key, old):
    """A valid value of a key other than old (in the key's unit)."""
    if key.kind == "boolean":
        return not old
    if key.kind == "choice":
        return next(o for o in key.options if o != old)
    if key.kind == "integer":
        return int(key.lo) + 1 if old != int(key.lo) + 1 else int(key.lo) + 2
    if key.kind == "vector":
        return [key.hi / 2] * (key.n or 2)
    half = old * 0.5
    return (
        half
        if old and half >= (key.lo or 0.0) and not (key.lo_open and half <= key.lo)
        else (key.lo + key.hi) / 2
    )


def test_numpy_and_list_values_are_taken_in_their_declared_form():
    s = NmpcSettings(horizon=np.int64(5), substeps=2.0, w_rate=np.float32(0.5), knudsen=[1e-3, 5])
    assert type(s.horizon) is int and s.horizon == 5 and type(s.substeps) is int
    assert type(s.w_rate) is float and s.knudsen == (1e-3, 5.0)
    assert hash(s) == hash(NmpcSettings(horizon=5, substeps=2, w_rate=0.5, knudsen=(1e-3, 5.0)))
    with pytest.raises(InputError, match=r"nmpc.substeps: expected a whole number, got 2.5"):
        NmpcSettings(substeps=2.5)


def test_a_value_with_a_unit_factor_reads_back_as_written():
    # 7 arcsec in, 7 arcsec back (not 6.999999999999999): the campaign table's read-back
    sc = load_scenario(HOLD, duration_s=10.0, overrides={"nmpc.theta_scale_arcsec": 7.0})
    assert sc.nmpc.toml_value("theta_scale_arcsec") == 7.0
    with pytest.raises(InputError) as e:
        NmpcSettings(theta_scale_rad=-7.0 * ARCSEC_RAD)
    assert str(e.value) == "nmpc.theta_scale_arcsec: must be > 0 arcsec, got -7.0"


def test_every_file_setting_reaches_its_field():
    """Each declared key of every settings table of a scenario ([sensors.*], [estimator],
    [nmpc], [pd], [torque], [control_filter]), set to another valid value, changes exactly
    its field of the scenario's settings (none is accepted and dropped)."""
    base = load_scenario(HOLD, duration_s=10.0)
    for table in settings_tables():
        own = settings_of(base, table)
        for f, d in table.declared():
            if d.toml is None or d.key.kind == "custom":  # custom kinds: their own tests
                continue
            name = f"{table.TABLE}.{d.toml}"
            new = _another_value(d.key, own.toml_value(d.toml))
            if name == "nmpc.horizon":  # the horizon in intervals at 1 s: 3 intervals, 3 s
                new = 3
            elif name.endswith(".dt_s"):  # a whole multiple of problem.dt_s = 1 s
                new = 2.0  # (hold_srp's horizon = 10 intervals stays 10)
            sc = load_scenario(HOLD, duration_s=10.0, overrides={name: new})
            got = settings_of(sc, table)
            assert got.toml_value(d.toml) == pytest.approx(new), name
            changed = {
                g.name
                for g in dataclasses.fields(got)
                if getattr(got, g.name) != getattr(own, g.name)
            }
            assert changed == {f.name}, (name, changed)


def test_the_docs_list_every_declared_key():
    text = (ROOT / "docs" / "keys.md").read_text()
    for table in settings_tables():
        for name in table.keys():
            assert f"| `{name}` |" in text, name


def _stage(sc, x, wr, wq):
    """The NMPC stage at x with no step (residuals and bounds at x itself), floats."""
    import casadi as ca

    from radopt.mpc.nmpc import stage_terms

    m = sc.model
    phi = lambda x, u, p, dt: (x, None)  # noqa: E731
    v = ca.DM.zeros(m.nu)
    pv = ca.DM(sc.controller_params.to_vector())
    _, res, _, _, ubg = stage_terms(
        m, sc.nmpc, phi, ca.DM(x), v, v, pv, ca.DM([1.0, 0, 0, 0]), ca.DM(wr), wq
    )
    return [np.asarray(ca.DM(r)).ravel() for r in res], ubg


def test_the_nmpc_keys_that_were_code_only_act_on_the_stage():
    """nmpc.margin, rate_cap_radps, w_rate_cap, w_transverse and observer_beta, exposed as
    file keys by issue 23, each change what the NMPC computes (values worked by hand)."""
    from radopt.mpc.nmpc import FullNMPC

    over = {
        "nmpc.margin": 0.02,
        "nmpc.rate_cap_radps": 1e-3,
        "nmpc.w_rate_cap": 5.0,
        "nmpc.w_transverse": 4.0,
        "nmpc.w_rate": 1.0,
        "nmpc.rate_scale_radps": 1e-3,
        "nmpc.observer_beta": 0.2,
    }
    sc = load_scenario(HOLD, duration_s=10.0, overrides=over)
    lay = sc.model.layout
    x0 = np.asarray(sc.model.initial_state(np.array([1.0, 0, 0, 0]), np.zeros(3)), float)
    # margin: every dT row's upper bound is 1 - margin = 0.98
    _, ubg = _stage(sc, x0, np.zeros(3), 1.0)
    assert ubg[0] == pytest.approx(0.98)
    # rate cap (hold, wq = 1): a rate error of 3e-3 about x is 2 caps over:
    # w_rate_cap * (3e-3 - 1e-3) / 1e-3 = 5 * 2 = 10 on x, 0 on y, z
    x = lay.with_rate(x0, [3e-3, 0.0, 0.0])
    res, _ = _stage(sc, x, np.zeros(3), 1.0)
    np.testing.assert_allclose(res[2], [10.0, 0.0, 0.0], atol=1e-12)
    # w_transverse (spin about z, wq = 0): the rate error across the axis weighs 4x:
    # w_rate * k_tr * de / rate_scale = 1 * 4 * 1e-3 / 1e-3 = 4 on x; along z 1
    x2 = lay.with_rate(x0, [1e-3, 0.0, 0.1 + 1e-3])
    res2, _ = _stage(sc, x2, [0.0, 0.0, 0.1], 0.0)
    np.testing.assert_allclose(res2[1], [4.0, 0.0, 1.0], atol=1e-9)
    # observer_beta: the per-sample gain at the 1 s control interval is 1 - (1 - 0.2)^1
    ctrl = FullNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
    assert ctrl.obs.beta == pytest.approx(0.2)


@pytest.mark.parametrize(
    "outages, needle",
    [
        ([(1.0, 2.0, 3.0)], "outages_s[0]: expected [t_start, t_end] (two finite numbers)"),
        ([(2.0, 1.0)], "outages_s[0]: t_end must be > t_start"),
        ([(1.0, 5.0), (4.0, 6.0)], "outages_s[1]: windows must be ordered and not overlap"),
    ],
)
def test_star_tracker_outages_fail_from_code_as_from_a_file(outages, needle):
    """One check of the outage windows: in code (once a bare ValueError for three numbers)
    and from a file, the same message naming the key and the window."""
    from radopt.estimation.config import StarTrackerConfig

    with pytest.raises(InputError) as code_err:
        StarTrackerConfig(outages_s=outages)
    with pytest.raises(InputError) as file_err:
        load_scenario(
            HOLD, overrides={"sensors.star_tracker.outages_s": [list(w) for w in outages]}
        )
    assert str(code_err.value).startswith("sensors.star_tracker." + needle)
    assert str(file_err.value) == "hold_srp.toml: " + str(code_err.value)


def test_gyro_vectors_take_one_number_for_three():
    from radopt.estimation.config import GyroConfig

    g = GyroConfig(scale_factor_error=np.int64(0), bias_initial_radps=1e-4)
    assert g.scale_factor_error == (0.0, 0.0, 0.0) and g.bias_initial_radps == (1e-4,) * 3
    with pytest.raises(InputError, match="sensors.gyro.scale_factor_error: expected 3 numbers"):
        GyroConfig(scale_factor_error=True)


# --- every other file: a setting built in code fails as the file's key does -------------------


def _spacecraft():
    from radopt.spacecraft.loader import load_spacecraft

    return load_spacecraft()


def _ocp():
    from radopt.ocp import load_ocp

    return load_ocp("slew_90deg")


def _design():
    from radopt.design.problem import load_design

    return load_design("design_3u")


def _campaign():
    return load_campaign("campaign_hold")


def _scenario():
    return load_scenario(HOLD, duration_s=10.0)


def _open_loop():
    from radopt.dynamics.open_loop import load_open_loop

    return load_open_loop("open_loop_step")


_INDEX_REQUIREMENT = {"index": "RPE", "max_arcsec": 5.0}
_OWN_TED = {
    "name": "own",
    "seebeck_V_per_K": 6e-3,
    "resistance_ohm": 0.5,
    "conductance_W_per_K": 0.03,
    "current_max_A": 2.0,
    "voltage_max_V": 2.0,
    "mass_kg": 1e-3,
    "side_m": 5e-3,
}


def _file_cases():
    """(settings class, the code's base instance, file name, load, where the key sits in the
    file's data: a function of the key giving the path of tables and indices)."""
    from radopt.campaign.spec import CampaignSpec, Dispersion, Requirement
    from radopt.design.problem import DesignProblem
    from radopt.design.teds import CATALOGUE, TedModule
    from radopt.dynamics.open_loop import OpenLoopProblem
    from radopt.mpc.scenario import MpcScenario, Phase
    from radopt.ocp.problem import GridSettings, OcpLimits, OcpProblem, SolverSettings
    from radopt.physics.ted import TedParams
    from radopt.scenario import Disturbances, Initial, Mismatch
    from radopt.spacecraft.model import Limits, Spacecraft, Surface, Vane

    def dotted(name):
        return name.split(".")

    def on_actuator(name):
        return ["actuators", 0, *name.split(".")]

    return [
        (Spacecraft, lambda: _spacecraft(), "cubesat_3u.toml", _spacecraft, dotted),
        (Surface, lambda: _spacecraft().surface, "cubesat_3u.toml", _spacecraft, dotted),
        (Limits, lambda: _spacecraft().limits, "cubesat_3u.toml", _spacecraft, dotted),
        (Vane, lambda: _spacecraft().pairs[0].vane, "cubesat_3u.toml", _spacecraft, on_actuator),
        (
            TedParams,
            lambda: _spacecraft().pairs[0].ted,
            "cubesat_3u.toml",
            _spacecraft,
            on_actuator,
        ),
        (OcpProblem, _ocp, "slew_90deg.toml", _ocp, dotted),
        (OcpLimits, lambda: _ocp().limits, "slew_90deg.toml", _ocp, dotted),
        (GridSettings, lambda: _ocp().grid, "slew_90deg.toml", _ocp, dotted),
        (SolverSettings, lambda: _ocp().solver, "slew_90deg.toml", _ocp, dotted),
        (Disturbances, lambda: _ocp().disturbances, "slew_90deg.toml", _ocp, dotted),
        (DesignProblem, _design, "design_3u.toml", _design, dotted),
        (
            TedModule,
            lambda: CATALOGUE["QC-17-1.0-2.5"],
            "design_3u.toml",
            _design,
            lambda name: ["teds", 0, name.split(".")[1]],
        ),
        (CampaignSpec, _campaign, "campaign_hold.toml", _campaign, dotted),
        (
            Dispersion,
            lambda: _campaign().dispersions[0],
            "campaign_hold.toml",
            _campaign,
            lambda name: ["dispersions", 0, name.split(".")[1]],
        ),
        (
            Requirement,
            lambda: Requirement(index="RPE", window_s=10.0, max_arcsec=5.0),
            "campaign_hold.toml",
            _campaign,
            lambda name: ["requirements", -1, name.split(".")[1]],
        ),
        (MpcScenario, _scenario, "hold_srp.toml", _scenario, dotted),
        (
            Phase,
            lambda: _scenario().phases[0],
            "hold_srp.toml",
            _scenario,
            lambda name: ["phases", 0, name.split(".")[1]],
        ),
        (Mismatch, Mismatch, "hold_srp.toml", _scenario, dotted),
        (Initial, Initial, "hold_srp.toml", _scenario, dotted),
        (OpenLoopProblem, _open_loop, "open_loop_step.toml", _open_loop, dotted),
    ]


def _bounded_settings_of_every_file():
    out = []
    for cls, base, fname, load, where in _file_cases():
        for f, d in cls.declared():
            if d.toml is not None and d.key.kind in ("number", "integer", "vector"):
                if _past_the_edge(d.key) is not None:
                    out.append(
                        pytest.param(
                            cls, base, fname, load, where, f.name, d, id=cls.name_of(f.name)
                        )
                    )
    return out


def _metric_keys():
    return {"requirements.max", "requirements.quantile"}


@pytest.mark.parametrize(
    "cls, base, fname, load, where, field, decl", _bounded_settings_of_every_file()
)
def test_every_file_setting_out_of_range_fails_in_code_as_in_its_file(
    monkeypatch, cls, base, fname, load, where, field, decl
):
    """Spacecraft, OCP, design, campaign, scenario and open-loop files alike: each bounded
    setting past its edge, once in the file and once on an object built in code, gives the
    same reason naming the same key (the file's message adds the file and the table's place,
    e.g. actuators[0].vane.length_m for the code's vane.length_m)."""
    import radopt.campaign.spec as spec_mod
    import radopt.scenario as scenario_mod
    import radopt.spacecraft.loader as loader_mod
    from radopt.config import read_toml as real_read_toml

    name = cls.name_of(field)
    edge = _past_the_edge(decl.key)
    bad = [edge] * decl.key.n if decl.key.kind == "vector" else edge
    path = where(name)
    if name in _metric_keys():  # the shipped campaign's last requirement is a metric one
        path = ["requirements", 0, path[-1]]

    def read(p, what="file"):
        data, got = real_read_toml(p, what)
        if got == fname:
            if path[0] == "requirements" and path[1] == -1:
                data["requirements"].append(dict(_INDEX_REQUIREMENT))
            if path[0] == "teds":
                data["teds"] = [dict(_OWN_TED)]
            node = data
            for part in path[:-1]:
                node = node.setdefault(part, {}) if isinstance(part, str) else node[part]
            node[path[-1]] = bad
        return data, got

    for mod in (scenario_mod, spec_mod, loader_mod):
        monkeypatch.setattr(mod, "read_toml", read)
    K._base.cache_clear()
    with pytest.raises(InputError) as file_err:
        load()
    monkeypatch.undo()
    K._base.cache_clear()
    obj = base()
    si = (
        tuple(v * decl.to_si for v in bad)
        if decl.key.kind == "vector"
        else (bad * decl.to_si if decl.key.kind == "number" else bad)
    )
    with pytest.raises(InputError) as code_err:
        dataclasses.replace(obj, **{field: si})
    f_msg, c_msg = str(file_err.value), str(code_err.value)
    assert c_msg.startswith(f"{name}: ")
    f_key, f_rest = f_msg.split(": ", 2)[1:]
    assert re.sub(r"\[-?\d+\]", "", f_key).endswith(name), (f_msg, c_msg)
    c_rest = c_msg.split(": ", 1)[1]
    # the same reason; the value may differ in its last digit after a unit round trip
    assert f_rest.split(", got ")[0] == c_rest.split(", got ")[0], (f_msg, c_msg)
    f_got, c_got = f_rest.split(", got ")[1], c_rest.split(", got ")[1]
    assert f_got.partition(":")[2] == c_got.partition(":")[2]  # a hint after the value too
    if decl.key.kind != "vector":
        assert float(c_got.split(":")[0]) == pytest.approx(float(bad), rel=1e-12)


# --- review of the settings: the cases a second pair of eyes found ---------------------------


@pytest.mark.parametrize(
    ("fname", "path", "needle"),
    [
        ("design_3u.toml", ["design", "torque_required_Nm"], "design.torque_required_Nm: missing"),
        ("design_3u.toml", ["teds", 0, "side_m"], "teds[0].side_m: missing"),
        ("campaign_hold.toml", ["dispersions", 1, "key"], "dispersions[1].key: missing"),
    ],
)
def test_a_required_key_absent_from_its_file_is_named_missing(monkeypatch, fname, path, needle):
    """A required key left out of a design or campaign file was a TypeError traceback (exit
    1) after the settings moved onto dataclasses; it is the file's one-line error again."""
    import radopt.campaign.spec as spec_mod
    import radopt.scenario as scenario_mod
    from radopt.config import read_toml as real_read_toml
    from radopt.design.problem import load_design

    def read(p, what="file"):
        data, got = real_read_toml(p, what)
        if got == fname:
            if path[0] == "teds":
                data["teds"] = [dict(_OWN_TED)]
            node = data
            for part in path[:-1]:
                node = node[part]
            del node[path[-1]]
        return data, got

    monkeypatch.setattr(scenario_mod, "read_toml", read)
    monkeypatch.setattr(spec_mod, "read_toml", read)
    load = load_design if fname.startswith("design") else load_campaign
    with pytest.raises(InputError) as err:
        load(fname.removesuffix(".toml"))
    assert str(err.value) == f"{fname}: {needle}"


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"metric": "pointing_rms_arcsec"}, "requirements.max: missing"),
        ({"index": "MPE"}, "requirements.max_arcsec: missing"),
        (
            {"metric": "pointing_rms_arcsec", "max": 1.0, "index": "APE", "max_arcsec": 2.0},
            "requirements.metric: is for a metric requirement",
        ),
        (
            {"metric": "pointing_rms_arcsec", "max": 1.0, "axis": "roll"},
            "requirements.axis: is for an index requirement",
        ),
    ],
)
def test_a_requirement_built_in_code_follows_the_files_rules(kw, needle):
    from radopt.campaign.spec import Requirement

    with pytest.raises(InputError, match="^" + re.escape(needle)):
        Requirement(**kw)


def test_a_derived_zero_torque_box_is_fine_for_the_thermal_actuator(monkeypatch, tmp_path):
    """An under-actuated spacecraft (no authority about x and z) was refused at load for a
    key the file never set; the box only binds the ideal actuator, which needs it > 0."""
    import radopt.ocp.problem as P

    monkeypatch.setattr(P, "axis_authority_Nm", lambda sc, dT: np.array([0.0, 2.07e-6, -0.0]))
    p = P.load_ocp("spinup_1rpm")
    assert p.model.actuator == "thermal" and p.limits.torque_max_Nm[1] == 2.07e-6
    f = tmp_path / "ideal.toml"
    text = resolve_problem("spinup_1rpm").read_text()
    f.write_text(text.replace('actuator = "thermal"', 'actuator = "ideal"', 1))
    with pytest.raises(InputError, match=r"ideal\.toml: limits\.torque_max_Nm: the ideal actuator"):
        P.load_ocp(f)
