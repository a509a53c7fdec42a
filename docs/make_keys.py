"""Write docs/keys.md from the loaders' key tables (`python docs/make_keys.py`).

Each loader keeps every key's kind, accepted range, unit, default and meaning in one table
(``KEYS``); this script renders them per file kind. tests/test_input_validation.py checks
that docs/keys.md is what this script writes.
"""

from __future__ import annotations

from pathlib import Path

OUT = Path(__file__).with_name("keys.md")

HEADER = """# Problem-file keys

Every key radopt reads from a spacecraft, OCP, scenario or open-loop file, with the values it
accepts, its unit and its default (*required*: no default). Generated from the loaders' key
tables by `python docs/make_keys.py` (do not edit by hand; `tests/test_input_validation.py`
checks it is current).

Rules that hold for every key:

- A value outside its range, of the wrong type, NaN or infinite is an error naming the file,
  the key path and the value (`radopt` exits 2); nothing is clipped, rounded or replaced.
- An unknown key or table is an error (it is usually a typo).
- Integers take a TOML integer or a float that is exactly integral (`intervals = 40.0` is 40;
  `2.7` is an error). Booleans are `true` / `false`, never numbers.
- `[a, b]` includes both ends, `(a, b]` excludes a. A *resource ceiling* bounds the memory or
  time a run takes (steps, horizons, intervals); the message says so.
- A file must be UTF-8 text (a binary or UTF-16 file is reported as "not a UTF-8 TOML file").

Limits (`[limits]`) follow one rule everywhere (`solve`, `mpc`, `compare-controllers`,
`allocate`, `geometry`, the library's loaders): a key set in the problem file wins; else the
spacecraft file's `[limits]`; else the one default of each limit: `dT_max_K` 2 K (the force
model's validity, paper section 6), `power_max_W` 0.05 W, `current_max_A` the weakest TED's
rating (the shipped spacecraft files set 0.2 A). The shipped problem files set none of the
three, so editing the spacecraft file changes every command. Every summary (`summary.json`
"limits", and the text output) gives each limit in force and where it came from ("problem
file X", "spacecraft file Y" or "default (...)"). The ideal actuator's `torque_max_Nm` and the
Knudsen band are problem-file keys with the defaults below.
"""


def _section(title: str, intro: str, tables: list[dict]) -> str:
    from radopt.config import keys_markdown

    keys: dict = {}
    for t in tables:
        keys.update(t)
    return f"\n## {title}\n\n{intro}\n\n{keys_markdown(keys)}"


def render() -> str:
    """The text of docs/keys.md."""
    from radopt.campaign import spec as campaign_spec
    from radopt.dynamics import open_loop
    from radopt.mpc import scenario as mpc_scenario
    from radopt.ocp import problem as ocp_problem
    from radopt.scenario import KEYS as SHARED
    from radopt.spacecraft import loader

    def shared(*prefixes: str) -> dict:
        return {k: v for k, v in SHARED.items() if k.startswith(prefixes)}

    ocp_shared = shared("problem.", "disturbances.")
    all_shared = shared("problem.", "disturbances.", "mismatch.", "initial.")
    parts = [
        HEADER,
        _section(
            "Spacecraft files (`problems/spacecraft/*.toml`)",
            "Read by `radopt.load_spacecraft`. `vane` and `ted` are inline tables on an "
            "actuator (for all its pairs) or on a pair; a pair's own value wins. After the "
            "keys are read, every pair's TEDs must be able to hold +-dT_max_K at the sink "
            "temperature, and `limits.current_max_A` may not exceed the weakest TED's rating.",
            [loader.KEYS],
        ),
        _section(
            "OCP files (`radopt solve`, e.g. `problems/slew_90deg.toml`)",
            "Tables `[problem]`, `[maneuver]`, `[limits]`, `[grid]`, `[solver]`, "
            "`[disturbances]`. `[solver]` holds IPOPT options, each checked with IPOPT; the "
            "ones below are also range-checked here.",
            [ocp_shared, ocp_problem.KEYS],
        ),
        _section(
            "Closed-loop scenario files (`radopt mpc`, e.g. `problems/hold_srp.toml`)",
            "Tables `[problem]`, `[initial]`, `[[phases]]`, `[disturbances]`, `[mismatch]`, "
            "`[sensors]`, `[estimator]`, `[[failures]]`, `[limits]`, `[nmpc]`, `[pd]`, "
            "`[torque]`, `[actuator]`, `[pointing]`, `[control_filter]` (the last two: "
            "docs/pointing.md); the sensors' and the estimator's models and defaults are in "
            "docs/estimation.md. `--duration` "
            "shortens a run (a whole number of dt_s); the hold window is then cut at the "
            "run's end, and a run that ends before the window starts is scored over its "
            "whole length (a warning is logged).",
            [all_shared, mpc_scenario.scenario_keys()],
        ),
        _section(
            "Open-loop files (`radopt simulate`, e.g. `problems/open_loop_step.toml`)",
            "Tables `[problem]`, `[initial]`, `[disturbances]`, `[mismatch]`, "
            "`[[schedule]]` (or the key `schedule_csv`). Each schedule entry holds from its "
            "t_s until the next; two entries may not start at the same time.",
            [all_shared, open_loop.KEYS],
        ),
        _section(
            "Campaign files (`radopt campaign`, e.g. `problems/campaign_hold.toml`)",
            "Tables `[campaign]`, `[[dispersions]]`, `[[requirements]]` (docs/montecarlo.md). "
            "A dispersion's parameters depend on `dist`: normal and lognormal take mean, "
            "sigma; uniform low, high; truncnormal mean, sigma, low, high; choice values "
            "(and weights). Its `key` must be one of the dispersible keys listed in "
            "docs/montecarlo.md; its values are checked like the scenario file's own.",
            [campaign_spec.KEYS],
        ),
    ]
    return "".join(parts)


if __name__ == "__main__":
    OUT.write_text(render())
    print(OUT)
