"""No public JSON key changes: the key sets of every summary the shipped problems produce
(summary.json and --json) against tests/data/summary_keys.json, written by the code before
the settings, the CLI and the run metrics were reorganised (issue 23; tests/summary_keys.py
writes the file), and written again on purpose since, for added keys only: the closed
loop's "limits_violated" and the campaign's "status" (issue 25), the closed loop's
"environment" (issue 22), the closed loop's "fdir" and the campaign's "fdir.*" metrics
(issue 21). A key that moved, vanished
or was renamed fails here; a new key does too, until the file is written again on purpose
(`python tests/summary_keys.py tests/data/summary_keys.json`)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import summary_keys as S  # noqa: E402

STORED = json.loads((Path(__file__).parent / "data" / "summary_keys.json").read_text())
SHORT = os.environ.get("RADOPT_SHORT") == "1"
# CI (RADOPT_SHORT): every command, and the closed loop's three controllers on hold_srp and
# the PD on the other scenarios (their keys are the same; each controller on each scenario
# in the long form); the design search (48 s, its keys checked by tests/test_design.py) only
# in the long form.
SHORT_SKIP = {f"mpc {s} {c}" for s in S.MPC_SCENARIOS[1:] for c in ("full", "torque")} | {
    "design design_3u"
}
NAMES = [n for n, _, _ in S.commands(Path("/unused"))]


def test_the_stored_key_sets_cover_every_command():
    stored = {k.rsplit(" ", 1)[0] for k in STORED}
    assert stored == set(NAMES), stored ^ set(NAMES)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_public_json_keys_are_unchanged(name, tmp_path):
    if SHORT and name in SHORT_SKIP:
        pytest.skip("long form only (RADOPT_SHORT)")
    got = S.collect(tmp_path, only=(name,))
    for which, keys in got.items():
        assert which in STORED, which
        want = set(STORED[which])
        assert set(keys) == want, {
            "gone": sorted(want - set(keys)),
            "new": sorted(set(keys) - want),
        }
