"""`radopt simulate` on the example problem file, and problem-file errors."""

import json

import numpy as np
import pytest

from radopt.cli import main
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K
from radopt.spacecraft.loader import PROBLEMS_DIR, load_spacecraft


def test_simulate_example(capsys, tmp_path):
    rc = main(
        ["simulate", str(PROBLEMS_DIR / "open_loop_step.toml"), "--out", str(tmp_path), "--json"]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert d["steps"] == 600
    for f in ("summary.json", "trajectory.npz", "trajectory.csv", "log.csv", "trajectory.png"):
        assert (tmp_path / f).exists()
    tr = np.load(tmp_path / "trajectory.npz")
    assert tr["x"].shape == (601, 55)
    # pairs 0 and 1 push along +y at z = +-8.5 cm on the +x face: pure z torque
    tau = tr["y_torque_Nm"]
    assert np.abs(tau[:, :2]).max() < 1e-12 * np.abs(tau[:, 2]).max() + 1e-20
    # torque is B dT at every sample (the same effectiveness matrix as the allocator)
    B = effectiveness_matrix_Nm_per_K(load_spacecraft())
    np.testing.assert_allclose(tau[100], B @ tr["y_dT_K"][100], rtol=1e-9, atol=1e-16)
    # energy: electrical in >= rejected (the rest is stored in the vanes)
    assert d["energy_in_J"] > d["energy_to_sink_J"] > 0
    # log.csv streamed one row per step plus a header
    assert sum(1 for _ in open(tmp_path / "log.csv")) == 601


@pytest.mark.parametrize(
    "text, msg",
    [
        ("[problem]\nduration_s = 10\n[initial]\nq = [1, 0.2, 0, 0]\n", "initial.q is not a unit"),
        (
            "[problem]\nduration_s = 10\n[[schedule]]\nt_s = 0\nvalues = [0.1, 0.2]\n",
            "schedule[0].values: expected 24 numbers",
        ),
        ("[problem]\nduration_s = 10\nactuator = 'wheels'\n", "problem.actuator: must be one of"),
        ("[problem]\nduration_s = 10\n[mismatch]\nforce_gian = 1.1\n", "mismatch.force_gian"),
        ("[problem]\nduration_s = 10\nspacecraft = 'nope.toml'\n", "not found"),
    ],
)
def test_problem_file_errors(tmp_path, capsys, text, msg):
    f = tmp_path / "p.toml"
    f.write_text(text)
    rc = main(["simulate", str(f), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert msg in err and err.count("\n") == 1
