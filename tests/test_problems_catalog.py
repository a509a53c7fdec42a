"""Shipped problem files: listing, name resolution, copying, and the CLI commands that use them."""

import json
from pathlib import Path

import pytest

import radopt
import radopt.campaign
import radopt.design
from radopt.cli import main
from radopt.errors import InputError
from radopt.problems import PROBLEMS_DIR, copy_problem, list_problems, resolve_problem

ROOT = Path(__file__).resolve().parent.parent
LOADERS = {
    "spacecraft": radopt.load_spacecraft,
    "ocp": radopt.load_ocp,
    "scenario": radopt.load_scenario,
    "open-loop": radopt.load_open_loop,
    "design": radopt.design.load_design,
    "campaign": radopt.campaign.load_campaign,
}


def test_the_top_level_problems_folder_is_the_package_data():
    assert (ROOT / "problems").is_symlink()
    assert (ROOT / "problems").resolve() == PROBLEMS_DIR
    assert PROBLEMS_DIR == (ROOT / "radopt" / "problems").resolve()


def test_list_covers_every_file_with_kind_and_description():
    infos = list_problems()
    assert {p.path for p in infos} == set(PROBLEMS_DIR.rglob("*.toml"))
    assert len({p.name for p in infos}) == len(infos)
    kinds = {p.name: p.kind for p in infos}
    assert kinds["cubesat_3u"] == "spacecraft" and kinds["slew_90deg"] == "ocp"
    assert kinds["hold_srp"] == "scenario" and kinds["open_loop_step"] == "open-loop"
    for p in infos:
        assert p.description.endswith(".") and "\n" not in p.description, p
        assert p.to_dict()["file"] == p.path.relative_to(PROBLEMS_DIR).as_posix()


@pytest.mark.parametrize("info", list_problems(), ids=lambda p: p.name)
def test_each_shipped_file_loads_with_the_loader_of_its_kind(info):
    LOADERS[info.kind](resolve_problem(info.name, kind=info.kind))


def test_resolve_names_and_paths(tmp_path, monkeypatch):
    assert resolve_problem("slew_90deg") == PROBLEMS_DIR / "slew_90deg.toml"
    assert resolve_problem("slew_90deg.toml", kind="ocp") == PROBLEMS_DIR / "slew_90deg.toml"
    assert resolve_problem("cubesat_3u", kind="spacecraft").name == "cubesat_3u.toml"
    # an existing file wins over a shipped name
    monkeypatch.chdir(tmp_path)
    (tmp_path / "slew_90deg.toml").write_text("")
    assert resolve_problem("slew_90deg.toml") == Path("slew_90deg.toml")
    with pytest.raises(InputError, match=r"'nope': no such file .* shipped: cubesat_3u, "):
        resolve_problem("nope")
    with pytest.raises(InputError, match=r"shipped ocp file, not a scenario file.*hold_srp"):
        resolve_problem("slew_90deg", kind="scenario")
    with pytest.raises(InputError, match="file not found"):
        resolve_problem("some/dir/slew_90deg.toml")


def test_copy_brings_the_spacecraft_and_loads_from_the_copy(tmp_path):
    written = copy_problem("slew_90deg", tmp_path)
    assert written == [tmp_path / "slew_90deg.toml", tmp_path / "spacecraft" / "cubesat_3u.toml"]
    sc_file = tmp_path / "spacecraft" / "cubesat_3u.toml"
    sc_file.write_text(sc_file.read_text().replace('name = "cubesat_3u"', 'name = "my_copy"'))
    prob = radopt.load_ocp(tmp_path / "slew_90deg.toml")
    assert prob.spacecraft.name == "my_copy"  # the copy's spacecraft, not the shipped one
    # the spacecraft copy now differs: kept unless overwrite
    with pytest.raises(InputError, match="already exists and differs"):
        copy_problem("hold_srp", tmp_path)
    assert not (tmp_path / "hold_srp.toml").exists()
    copy_problem("hold_srp", tmp_path, overwrite=True)
    assert radopt.load_spacecraft(sc_file).name == "cubesat_3u"
    copy_problem("hold_srp", tmp_path)  # identical files: nothing to refuse


def test_cli_problems_list_and_copy(tmp_path, capsys):
    assert main(["problems", "list", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert Path(d["dir"]) == PROBLEMS_DIR
    assert {"slew_90deg", "hold_srp", "cubesat_3u"} <= {p["name"] for p in d["problems"]}
    assert main(["problems", "list"]) == 0
    assert "hold_srp" in capsys.readouterr().out
    assert main(["problems", "copy", "hold_srp", str(tmp_path), "--json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    assert [Path(f).name for f in files] == ["hold_srp.toml", "cubesat_3u.toml"]
    assert main(["problems", "copy", "no_such", str(tmp_path)]) == 2
    assert "shipped:" in capsys.readouterr().err


def test_cli_geometry_takes_a_spacecraft_name(capsys):
    assert main(["geometry", "--spacecraft", "cubesat_3u", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["B_Nm_per_K"][0]) == 24
    assert main(["geometry", "--spacecraft", "hold_srp"]) == 2
    assert "not a spacecraft file" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "module", "loader", "file"),
    [
        (["solve", "slew_90deg"], "radopt.ocp", "load_ocp", "slew_90deg.toml"),
        (["mpc", "hold_srp"], "radopt.mpc.scenario", "load_scenario", "hold_srp.toml"),
        (["compare-controllers", "slew_settle"], "radopt.mpc.scenario", "load_scenario", None),
        (["simulate", "open_loop_step"], "radopt.dynamics.open_loop", "load_open_loop", None),
        (["bench", "mpc"], "radopt.mpc.scenario", "load_scenario", "hold_srp.toml"),
    ],
)
def test_cli_commands_take_shipped_names(argv, module, loader, file, monkeypatch, capsys):
    import importlib

    seen = []

    def fake(path, **kw):
        seen.append(Path(path))
        raise InputError("stop here")  # the command's work is tested elsewhere

    monkeypatch.setattr(importlib.import_module(module), loader, fake)
    assert main(argv) == 2
    assert "stop here" in capsys.readouterr().err
    expected = file or f"{argv[1]}.toml"
    assert seen == [PROBLEMS_DIR / expected]


def test_copy_of_a_campaign_brings_its_scenario_and_spacecraft(tmp_path):
    written = copy_problem("campaign_hold", tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in written] == [
        "campaign_hold.toml",
        "hold_srp.toml",
        "spacecraft/cubesat_3u.toml",
    ]
    spec = radopt.campaign.load_campaign(tmp_path / "campaign_hold.toml")
    assert Path(spec.scenario) == (tmp_path / "hold_srp.toml").resolve()  # the copy's own
    with pytest.raises(InputError, match="use radopt campaign"):
        resolve_problem(tmp_path / "campaign_hold.toml", kind="scenario")  # as `radopt mpc`
