"""Keys a file accepts reach what they configure (each was accepted but exercised by nothing)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radopt.cli import main
from radopt.config import TomlReader
from radopt.dynamics.quaternion import quat_from_axis_angle
from radopt.ocp.problem import load_ocp
from radopt.problems import PROBLEMS_DIR
from radopt.scenario import read_disturbances
from radopt.spacecraft.loader import DEFAULT_SPACECRAFT


def _ocp(tmp_path, *edits, shipped="slew_90deg"):
    text = (PROBLEMS_DIR / f"{shipped}.toml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    f = tmp_path / "p.toml"
    f.write_text(text)
    (tmp_path / "spacecraft").mkdir(exist_ok=True)
    (tmp_path / "spacecraft" / "cubesat_3u.toml").write_text(DEFAULT_SPACECRAFT.read_text())
    return load_ocp(f)


def test_q_target_replaces_axis_and_angle(tmp_path):
    # q_target = 90 deg about z, written out: cos 45 deg, 0, 0, sin 45 deg
    c = math.cos(math.pi / 4)
    p = _ocp(
        tmp_path,
        ("axis = [1.0, 0.0, 0.0]\nangle_deg = 90.0", f"q_target = [{c!r}, 0.0, 0.0, {c!r}]"),
    )
    np.testing.assert_allclose(p.q_target, quat_from_axis_angle([0, 0, 1], np.pi / 2), atol=1e-15)
    assert p.rotation_angle_rad == pytest.approx(np.pi / 2, rel=1e-12)
    np.testing.assert_allclose(p.rotation_axis_body, [0, 0, 1], atol=1e-12)


def test_w0_thermal_lag_and_file_print_level_reach_the_problem(tmp_path):
    p = _ocp(
        tmp_path,
        ("angle_deg = 90.0", "angle_deg = 90.0\nw0_radps = [1e-4, 0.0, 0.0]"),
        ("[grid]", "[grid]\nthermal_lag_s = 77.0"),
        ("[solver]", "[solver]\nfile_print_level = 3"),
    )
    assert p.w0_radps.tolist() == [1e-4, 0.0, 0.0]
    assert p.grid.thermal_lag_s == 77.0
    assert p.solver.options["file_print_level"] == 3


def test_srp_pressure_reaches_the_model_parameters():
    data = {"disturbances": {"srp_pressure_N_per_m2": 9.1e-6, "sun_I": [1.0, 0.0, 0.0]}}
    d = read_disturbances(TomlReader("s.toml", data))
    from radopt.dynamics.params import ModelParams

    p = d.params_at(ModelParams(inertia_kgm2=np.eye(3)), 0.0)
    assert p.srp_pressure_N_per_m2 == 9.1e-6


def test_problems_copy_force_overwrites_only_when_asked(tmp_path, capsys):
    assert main(["problems", "copy", "slew_90deg", str(tmp_path)]) == 0
    f = tmp_path / "slew_90deg.toml"
    f.write_text(f.read_text() + "\n# edited\n")
    assert main(["problems", "copy", "slew_90deg", str(tmp_path)]) != 0
    assert f.read_text().endswith("# edited\n")
    assert main(["problems", "copy", "slew_90deg", str(tmp_path), "--force"]) == 0
    assert f.read_text() == (PROBLEMS_DIR / "slew_90deg.toml").read_text()
