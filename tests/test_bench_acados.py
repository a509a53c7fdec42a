"""benchmarks/bench_acados.py without acados: the not-installed path, the same-NLP check, and
what `radopt bench mpc --peers` reports from its JSON."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "bench_acados.py"


def _load():
    spec = importlib.util.spec_from_file_location("bench_acados", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_acados"] = mod  # dataclasses look the module up
    spec.loader.exec_module(mod)
    return mod


def test_not_installed_says_so_and_keeps_the_last_measurement(tmp_path, monkeypatch, capsys):
    mod = _load()
    monkeypatch.setattr(mod, "import_acados", lambda: (None, None))
    out = tmp_path / "bench_acados.json"
    prev = {"status": "ok", "controllers": {"acados_hpipm": {"median_ms": 3.0}}}
    out.write_text(json.dumps(prev))
    assert mod.main(["--out", str(out)]) == 0
    assert mod.NOT_INSTALLED in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["status"] == "acados not installed"
    assert d["last_measurement"] == prev
    # and again: the measurement is still kept
    assert mod.main(["--out", str(out)]) == 0
    assert json.loads(out.read_text())["last_measurement"] == prev


def test_acados_ocp_is_the_full_nmpc_nlp():
    from radopt.mpc.nmpc import FullNMPC
    from radopt.mpc.scenario import load_scenario

    mod = _load()
    sc = load_scenario("hold_srp", duration_s=10.0, estimator="truth")
    full = FullNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)
    nlp = mod.AcadosNlp.build(sc.model, sc.controller_params, full.s)
    c = mod.check_same_nlp(full, nlp, sc.x0, trials=2)
    assert c["same"], c


def test_bench_peers_reads_the_acados_json(tmp_path):
    from radopt.mpc.bench import acados_peer

    assert acados_peer(str(tmp_path / "missing.json"))["status"] in (
        "not installed",
        "installed, not measured",
    )
    p = tmp_path / "bench_acados.json"
    ok = {
        "status": "ok",
        "date_utc": "2026-12-13T01:08:00Z",
        "controllers": {"acados_hpipm": {"median_ms": 3.2, "pointing_rms_arcsec": 0.0097}},
    }
    p.write_text(json.dumps({"status": "acados not installed", "last_measurement": ok}))
    d = acados_peer(str(p))
    assert d["status"].startswith("measured")
    assert d["controllers"]["acados_hpipm"]["median_ms"] == 3.2
