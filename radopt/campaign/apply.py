"""What a campaign may disperse, how a run's scenario is built, and what the plant ran with.

Dispersed keys are set into the scenario file's data before it is read
(``load_scenario(overrides=...)``), so every value passes the same checks as a value written
in the file. The table's columns are then read back from the scenario the run flies (the
plant's parameters, the sensors' settings, the initial state), not from the draws: a value
that did not reach the simulation cannot look as if it had.

Dispersible: the plant (``mismatch.*``), the environment (``disturbances.*``: the controllers'
model knows the environment too, so these rebuild the controller in every run), the sensors
(``sensors.*``), the command latency, the initial rate (``initial.w_radps``), random pair
failures (``failures``) and two initial-state errors drawn about a random axis:
``initial.attitude_error_deg`` (the plant starts rotated by this angle from the file's
attitude, which stays the reference) and ``initial.rate_error_radps`` (a rate of this
magnitude added to the file's). The controllers' and the control filter's numeric settings
([nmpc], [pd], [torque], [control_filter], as declared in their `radopt.settings` tables) are
dispersible too, for tuning studies: a run whose settings differ from the last one's on
its worker builds its controllers anew (campaign.worker.controllers_for). The spacecraft (the
controllers' own model), the limits and the estimator are not: they are the design.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import numpy as np

from radopt.campaign.draws import draw_run, run_seed
from radopt.campaign.keys import (
    INITIAL_ERRORS,
    _settings_table,
    base_scenario,
    key_components,
)
from radopt.campaign.spec import CampaignSpec
from radopt.dynamics.quaternion import (
    attitude_error_angle_rad,
    quat_from_axis_angle,
    quat_multiply,
)
from radopt.errors import InputError
from radopt.mpc.scenario import load_scenario, settings_of


def scenario_for_run(spec: CampaignSpec, run_id: int, draws: dict[str, Any] | None = None):
    """The scenario run run_id flies: the file with the run's draws and seed set."""

    draws = draw_run(spec, run_id) if draws is None else draws
    over: dict[str, Any] = {k: v for k, v in draws.items() if k not in INITIAL_ERRORS}
    if over.get("failures") == []:
        over["failures"] = None  # none: the key goes (a TOML array of tables is never empty)
    over["problem.seed"] = run_seed(spec, run_id)
    sc = load_scenario(
        spec.scenario, duration_s=spec.duration_s, estimator=spec.estimator, overrides=over
    )
    lay = sc.model.layout
    x0 = sc.x0
    if "initial.attitude_error_deg" in draws:
        e = draws["initial.attitude_error_deg"]
        dq = quat_from_axis_angle(e["axis"], np.radians(e["magnitude"]))
        x0 = lay.with_attitude(x0, quat_multiply(lay.quaternion(x0), dq))
    if "initial.rate_error_radps" in draws:
        e = draws["initial.rate_error_radps"]
        x0 = lay.with_rate(x0, lay.rate_radps(x0) + e["magnitude"] * np.asarray(e["axis"]))
    if x0 is not sc.x0:
        sc = dataclasses.replace(sc, x0=x0)
    return sc


def applied_value(spec: CampaignSpec, sc, key: str) -> Any:
    """The value of a dispersed key as the run's scenario holds it (plant, sensors, state)."""

    pl, ct, lay = sc.plant_params, sc.controller_params, sc.model.layout
    base = base_scenario(spec)
    if key == "mismatch.inertia_scale":
        return (np.diag(pl.inertia_kgm2) / np.diag(ct.inertia_kgm2)).tolist()
    if key == "mismatch.sink_temperature_offset_K":
        return pl.sink_temperature_K - ct.sink_temperature_K
    if key.startswith("mismatch."):
        return getattr(pl, key.split(".", 1)[1])
    if key.startswith("disturbances."):
        v = getattr(sc.disturbances, key.split(".", 1)[1])
        return np.asarray(v).tolist() if np.ndim(v) else float(v)
    if key.startswith(("orbit.", "environment.")):
        table, name = key.split(".", 1)
        v = getattr(sc.orbit, f"{table}_settings").toml_value(name)
        return np.asarray(v).tolist() if np.ndim(v) else float(v)
    if key == "problem.command_latency_s":
        return sc.command_latency_s
    if key == "initial.w_radps":
        return lay.rate_radps(sc.x0).tolist()
    if key == "initial.attitude_error_deg":
        ang = attitude_error_angle_rad(lay.quaternion(sc.x0), lay.quaternion(base.x0))
        return float(np.degrees(ang))
    if key == "initial.rate_error_radps":
        return float(np.linalg.norm(lay.rate_radps(sc.x0) - lay.rate_radps(base.x0)))
    if key == "failures":
        return [{"pair": int(p), "t_s": float(t)} for t, p in sc.failures]
    if key == "sensors.attitude_noise_arcsec":
        return sc.noise_attitude_arcsec
    if key == "sensors.rate_noise_radps":
        return sc.noise_rate_radps
    table = _settings_table(key)
    if table is not None:  # a declared setting: its value in the key's unit
        return settings_of(sc, table).toml_value(key[len(table.TABLE) + 1 :])
    raise KeyError(key)


def applied_columns(spec: CampaignSpec, sc) -> dict[str, Any]:
    """Table columns of the dispersed values as applied: ``key`` for numbers, ``key[i]`` per
    component of vectors, ``failures`` (JSON text) and ``failures.count``."""
    cols: dict[str, Any] = {}
    for d in spec.dispersions:
        v = applied_value(spec, sc, d.key)
        if d.key == "failures":
            cols["failures"] = json.dumps(v)
            cols["failures.count"] = len(v)
        elif isinstance(v, list):
            for i, x in enumerate(v):
                cols[f"{d.key}[{i}]"] = float(x)
        else:
            cols[d.key] = float(v)
    return cols


def dispersion_columns(spec: CampaignSpec) -> list[str]:
    """The dispersed-value column names, in file order."""
    out: list[str] = []
    for d in spec.dispersions:
        n = key_components(d.key)
        if d.key == "failures":
            out += ["failures", "failures.count"]
        elif n:
            out += [f"{d.key}[{i}]" for i in range(n)]
        else:
            out.append(d.key)
    return out


def validate_draws(spec: CampaignSpec, run_ids) -> None:
    """Build the scenarios of the runs holding each dispersion's extreme draws (and the
    first run), so a dispersion that makes the scenario invalid (a negative inertia, a sink
    out of range) is an InputError naming the key, the run and the value before any run."""

    run_ids = list(run_ids)
    if not run_ids:
        return
    draws = {i: draw_run(spec, i) for i in run_ids}
    check = {run_ids[0]}
    for d in spec.dispersions:
        vals = []
        for i in run_ids:
            v = draws[i][d.key]
            if isinstance(v, dict):
                v = v["magnitude"]
            vals.append(v)
        if d.dist == "choice":  # every distinct value once
            seen: dict[str, int] = {}
            for i, v in zip(run_ids, vals, strict=True):
                seen.setdefault(json.dumps(v, sort_keys=True), i)
            check |= set(seen.values())
            continue
        a = np.asarray(vals, dtype=float).reshape(len(run_ids), -1)
        for c in range(a.shape[1]):
            check |= {run_ids[int(np.argmin(a[:, c]))], run_ids[int(np.argmax(a[:, c]))]}
    for i in sorted(check):
        try:
            scenario_for_run(spec, i, draws[i])
        except InputError as exc:
            shown = {k: draws[i][k] for k in draws[i]}
            raise InputError(f"{spec.source}: run {i} draws {json.dumps(shown)}: {exc}") from None
