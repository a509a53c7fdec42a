"""One campaign run, as a worker flies it: build (or reuse) the controllers, fly, one row.

A worker builds the CasADi model's controllers once and reuses them across its runs: the
controller of a run depends only on the nominal model, which dispersions of the plant,
sensors, initial state and failures do not change (dispersions of the environment do, and
rebuild it). Before each run a reused controller is put back exactly in the state it had
when built (``Pristine``), so a run's result does not depend on which runs the worker flew
before it. Each run is single-threaded (BLAS through threadpoolctl; CasADi and numba run
serial here), so workers do not fight over the cores.
"""

from __future__ import annotations

import copy
import hashlib
import os
import socket
import threading
import time
import traceback
import types
from pathlib import Path
from typing import Any

import numpy as np

from radopt.campaign.apply import applied_columns, scenario_for_run
from radopt.campaign.draws import run_seed
from radopt.campaign.metrics import index_series, metrics_of, sample_column
from radopt.campaign.spec import CampaignSpec
from radopt.mpc.runner import make_backup, make_controller, measurement_uncertainty, run_closed_loop

_local = threading.local()  # per worker thread: the controllers built last (one entry)


def _is_extension(x: Any) -> bool:
    """A CasADi (SWIG) object: shared, never copied (a copy would free its pointer twice)."""
    t = type(x)
    return t.__module__.split(".")[0] == "casadi" or "__swig_destroy__" in dir(t)


def _extension_objects(x: Any, found: dict[int, Any], seen: set[int], depth: int = 0) -> None:
    """Collect what reachable from x cannot or must not be copied into found (by id)."""
    if id(x) in seen or depth > 12 or isinstance(x, str | bytes | int | float | np.ndarray):
        return
    seen.add(id(x))
    if _is_extension(x):
        found[id(x)] = x
        return
    if isinstance(x, dict):
        items = list(x.values())
    elif isinstance(x, list | tuple | set | frozenset):
        items = list(x)
    elif callable(x) or isinstance(x, types.ModuleType):  # code, not state
        found[id(x)] = x
        return
    elif not hasattr(x, "__dict__"):
        try:  # a capsule, a C object: shared if it cannot be copied
            copy.deepcopy(x)
        except Exception:  # noqa: BLE001
            found[id(x)] = x
        return
    else:
        items = list(vars(x).values())
    for v in items:
        _extension_objects(v, found, seen, depth + 1)


class Pristine:
    """Snapshot of an object's state, restorable in place.

    Saves a deep copy of every attribute (arrays, lists, observers, allocators); CasADi
    objects found inside (functions, their evaluation buffers) and the shared read-only
    objects passed in (the model, its spacecraft and parameters) are kept, not copied: they
    hold no run state. Arrays are restored in place, so NumPy buffers bound to a CasADi
    function stay bound.
    """

    def __init__(self, obj: Any, shared: tuple = ()) -> None:
        self.obj = obj
        keep: dict[int, Any] = {id(s): s for s in shared}
        _extension_objects(obj, keep, set(keep))
        keep.pop(id(obj), None)
        self._keep = keep
        self._names = set(vars(obj))
        self.saved = {n: copy.deepcopy(v, dict(keep)) for n, v in vars(obj).items()}

    def restore(self) -> Any:
        """Put the object back in its saved state; returns it."""
        d = vars(self.obj)
        for name, val in self.saved.items():
            d[name] = self._into(d.get(name), val)
        for name in set(d) - self._names:
            del d[name]  # attributes a run added
        return self.obj

    def _into(self, cur: Any, val: Any) -> Any:
        """val restored into cur where cur can take it in place (arrays, and lists and dicts
        of them: arrays bound to a CasADi buffer must stay the same objects), else a copy."""
        if (
            isinstance(cur, np.ndarray)
            and isinstance(val, np.ndarray)
            and cur.shape == val.shape
            and cur.dtype == val.dtype
        ):
            if not cur.flags.writeable:  # a frozen settings array: no run can have changed it
                return cur
            cur[...] = val
            return cur
        if isinstance(cur, list) and isinstance(val, list) and len(cur) == len(val):
            for i, v in enumerate(val):
                cur[i] = self._into(cur[i], v)
            return cur
        if isinstance(cur, dict) and isinstance(val, dict) and cur.keys() == val.keys():
            for k, v in val.items():
                cur[k] = self._into(cur[k], v)
            return cur
        return copy.deepcopy(val, dict(self._keep))


def _pristine(obj: Any, sc) -> Pristine:
    return Pristine(obj, shared=(sc.model, sc.model.sc, sc.controller_params))


def controller_fingerprint(spec: CampaignSpec, sc) -> str:
    """What the controllers of a run are built from: same fingerprint, same controllers.

    Everything make_controller and make_backup read from the scenario: the nominal model's
    parameters, the controllers' settings, the allocator, the interval, and how far the
    torque-level power guard must allow for the sensing (runner.measurement_uncertainty).
    """

    parts = (
        spec.scenario,
        spec.controller,
        sc.controller_params.to_vector().tobytes(),
        repr(sc.nmpc),
        repr(sc.pd),
        repr(sc.torque),
        sc.allocator,
        sc.dt_s,
        sorted(measurement_uncertainty(sc).items()),
    )
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def controllers_for(spec: CampaignSpec, sc) -> tuple[Any, Any, float]:
    """(controller, backup PD, build time s) for the run's scenario: built once per worker
    thread and fingerprint, restored to their built state on every later call."""

    fp = controller_fingerprint(spec, sc)
    cached = getattr(_local, "entry", None)
    if cached is not None and cached[0] == fp:
        _, ctrl, backup = cached
        return ctrl.restore(), backup.restore(), 0.0
    t0 = time.perf_counter()
    _local.entry = None  # one entry: free the previous controllers first
    ctrl = _pristine(make_controller(sc, spec.controller), sc)
    backup = _pristine(make_backup(sc), sc)
    _local.entry = (fp, ctrl, backup)
    return ctrl.obj, backup.obj, time.perf_counter() - t0


def single_threaded():
    """Context that keeps BLAS/OpenMP pools at one thread (threadpoolctl)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def fly(spec: CampaignSpec, run_id: int, out_dir: str | Path | None = None):
    """(scenario, RunOutput, build time s) of run run_id; out_dir writes its full logs."""

    sc = scenario_for_run(spec, run_id)
    ctrl, backup, build_s = controllers_for(spec, sc)
    run = run_closed_loop(sc, ctrl, out_dir=out_dir, progress=False, backup=backup)
    return sc, run, build_s


def run_row(spec: CampaignSpec, run_id: int) -> dict[str, Any]:
    """One table row: run id, seed, status, dispersed values as applied, metrics, timing.

    Never raises for a failing run: the row carries status "error" and the traceback.
    """

    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "run_id": int(run_id),
        "seed": run_seed(spec, run_id),
        "status": "error",
        "error": None,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    try:
        with single_threaded():
            sc, run, build_s = fly(spec, run_id)
        row.update(applied_columns(spec, sc))
        row["status"] = run.summary["status"]
        row["error"] = run.summary.get("error")
        row.update(metrics_of(run.summary))
        row.update(sample_columns(spec, sc, run))
        row["setup_s"] = build_s
    except Exception as exc:  # noqa: BLE001 - a run that raises is recorded, the campaign goes on
        row["error"] = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=20)}"
    row["wall_s"] = time.perf_counter() - t0
    return row


def sample_columns(spec: CampaignSpec, sc, run) -> dict[str, list[float]]:
    """The run's index samples (arcsec) for the campaign's ensemble and mixed statistics."""

    if run.pointing_errors is None or run.summary.get("error") is not None:
        return {}
    out = {}
    for axis, index, w in spec.sample_series():
        if index in ("PDE", "KDE") and w is None:
            w = sc.pointing.pde_window_s
        vals = index_series(run, axis, index, w, sc.hold_window_s, sc.pointing.pde_separation_s)
        # stored as float32 (runs.parquet): the row holds the same values a reader gets back
        out[sample_column(axis, index, w)] = np.asarray(vals, np.float32).astype(float).tolist()
    return out


def replay_files(spec: CampaignSpec, run_id: int) -> dict[str, bytes]:
    """Fly run run_id with full logs and plots in a temporary folder; its files by name
    (returned, not written: the worker may be on another machine)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix=f"radopt-run{run_id}-") as tmp:
        with single_threaded():
            fly(spec, run_id, out_dir=tmp)
        return {p.name: p.read_bytes() for p in Path(tmp).iterdir() if p.is_file()}
