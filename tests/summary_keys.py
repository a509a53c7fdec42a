"""The key sets of the JSON every shipped problem produces (summary.json and --json).

`python tests/summary_keys.py OUT.json` writes them; tests/test_summary_keys.py compares the
key sets the current code produces with tests/data/summary_keys.json, written from the code
before the settings and results were reorganised (issue 23), so a public key that moved,
vanished or was renamed is found. Values are not compared, only the key paths: nested keys
joined by ".", a list of objects as "key[]" with the union of its items' keys.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

MPC_SCENARIOS = ("hold_srp", "slew_settle", "spinup_hold", "telescope_hold", "centrifuge_4rpm")
MPC_CONTROLLERS = ("full", "torque", "pd")
SHORT_S = "5"


def key_paths(obj, prefix: str = "") -> set[str]:
    """Every key path of a JSON value."""
    out: set[str] = set()
    if isinstance(obj, dict):
        for k, v in obj.items():
            p = f"{prefix}.{k}" if prefix else str(k)
            out.add(p)
            out |= key_paths(v, p)
    elif isinstance(obj, list):
        for v in obj:
            if isinstance(v, dict | list):
                out |= key_paths(v, prefix + "[]")
    return out


def _run(argv: list[str]) -> tuple[int, dict | None]:
    """radopt argv in process with --json; (status, the JSON printed)."""
    from radopt.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main([*argv, "--json"])
    text = buf.getvalue().strip()
    return status, (json.loads(text) if text else None)


def _summary(folder: Path) -> dict:
    """The folder's summary.json (an error budget's budget.json, a design's design.json)."""
    for name in ("budget.json", "design.json", "summary.json"):
        if (folder / name).is_file():
            return json.loads((folder / name).read_text())
    raise FileNotFoundError(f"{folder}: no summary.json")


def commands(tmp: Path) -> list[tuple[str, list[str], Path | None]]:
    """(name, argv, folder whose summary.json is read, or None) of every command checked."""
    out: list[tuple[str, list[str], Path | None]] = []
    for s in MPC_SCENARIOS:
        for c in MPC_CONTROLLERS:
            d = tmp / f"mpc_{s}_{c}"
            out.append(
                (
                    f"mpc {s} {c}",
                    ["mpc", s, "--controller", c, "--duration", SHORT_S, "--out", str(d)],
                    d,
                )
            )
    d = tmp / "compare"
    out.append(
        (
            "compare-controllers hold_srp",
            ["compare-controllers", "hold_srp", "--duration", SHORT_S, "--out", str(d)],
            None,  # each controller's summary.json is the mpc command's
        )
    )
    d = tmp / "simulate"
    out.append(("simulate open_loop_step", ["simulate", "open_loop_step", "--out", str(d)], d))
    d = tmp / "design"
    out.append(("design design_3u", ["design", "design_3u", "--out", str(d)], d))
    d = tmp / "solve"
    out.append(("solve slew_90deg", ["solve", "slew_90deg", "--out", str(d)], d))
    d = tmp / "campaign"
    out.append(
        (
            "campaign campaign_hold",
            [
                "campaign",
                "campaign_hold",
                "--runs",
                "2",
                "--duration",
                SHORT_S,
                "--workers",
                "1",
                "--out",
                str(d),
            ],
            d,
        )
    )
    d = tmp / "budget"
    out.append(
        (
            "budget telescope_hold",
            [
                "budget",
                "telescope_hold",
                "--controller",
                "pd",
                "--seeds",
                "1",
                "--duration",
                "10",
                "--sources",
                "star_tracker_noise",
                "--out",
                str(d),
            ],
            d,
        )
    )
    out.append(("allocate", ["allocate", "--torque", "1e-9,0,0"], None))
    out.append(("geometry", ["geometry"], None))
    out.append(("allocators compare", ["allocators", "compare", "--n", "3"], None))
    out.append(("paper table1", ["paper", "table1"], None))
    return out


def collect(tmp: Path, only: tuple[str, ...] | None = None) -> dict[str, list[str]]:
    """name -> sorted key paths of the --json output ("NAME --json") and of summary.json."""
    out: dict[str, list[str]] = {}
    for name, argv, folder in commands(tmp):
        if only is not None and name not in only:
            continue
        status, printed = _run(argv)
        if status != 0:
            raise RuntimeError(f"radopt {' '.join(argv)} exited {status}")
        out[f"{name} --json"] = sorted(key_paths(printed))
        if folder is not None:
            out[f"{name} summary.json"] = sorted(key_paths(_summary(folder)))
    return out


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        keys = collect(Path(tmp))
    Path(sys.argv[1]).write_text(json.dumps(keys, indent=1, sort_keys=True) + "\n")
    print(sys.argv[1], sum(len(v) for v in keys.values()), "key paths")
