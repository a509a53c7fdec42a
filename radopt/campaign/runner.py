"""Run a campaign on Dask: a LocalCluster by default, any scheduler when given.

Runs are Dask tasks (``radopt.campaign.worker.run_row``); rows stream into DIR/runs.parquet
as they finish, with one event per run in DIR/campaign.log (JSON lines). ``resume`` skips the
runs already in the table. Afterwards the worst runs are re-flown with full logs
(DIR/worst/run_NNNNN/), failed runs' errors are written to DIR/failed/, and the statistics,
requirements and plots go to DIR/summary.json and DIR/figures/.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from radopt.campaign.apply import applied_columns, dispersion_columns, validate_draws
from radopt.campaign.draws import run_seed
from radopt.campaign.metrics import (
    FAILED,
    METRICS,
    TIMING,
    index_value,
    metrics_of,
    requirement_value,
    sample_column,
    statistics,
)
from radopt.campaign.spec import CampaignSpec
from radopt.campaign.table import TABLE_NAME, columns, read_rows, write_table
from radopt.campaign.worker import fly, replay_files, run_row, single_threaded
from radopt.errors import InputError, RadoptError
from radopt.jsonio import json_safe, write_json
from radopt.log import logger
from radopt.outdir import locked_out_dir
from radopt.pointing import INTERPRETATIONS
from radopt.provenance import file_sha256, provenance

SPEC_NAME = "campaign.json"
LOG_NAME = "campaign.log"
FAILED_LOGS_MAX = 10
"""Most runs whose plant failed that are re-flown with full logs (DIR/failed/run_NNNNN/)."""
WRITE_EVERY_S = 1.0
"""Most seconds between two rewrites of the table while runs finish."""


@dataclass(frozen=True)
class CampaignResult:
    """The report (the --json output), where it was written, and the rows by run id."""

    report: dict
    out_dir: Path
    rows: dict


def _worker_env() -> dict[str, str]:
    return {
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "NUMBA_NUM_THREADS": "1",
    }


SCHEDULER_TIMEOUT_S = 10
"""How long a campaign waits for a Dask scheduler to answer (--scheduler), s."""

WORKER_MEMORY_B = 512 * 2**20
"""Memory a campaign worker process may take (CasADi, the compiled stage, one run's logs),
bytes: the local cluster's size is capped by the memory available at this much a worker."""

WORKERS_PER_CORE_MAX = 4
"""Local workers beyond this many per core only queue for the cores (each is single-threaded)."""


def _memory_available_B() -> int | None:
    """Memory a new process can take without swapping, bytes: MemAvailable of /proc/meminfo
    (free memory plus the page cache the kernel gives back), else the free pages; None when
    neither can be read."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def workers_cap() -> tuple[int, str]:
    """(most local workers this machine holds, why): WORKERS_PER_CORE_MAX a core, and the
    available memory at WORKER_MEMORY_B a worker."""
    cores = os.cpu_count() or 1
    avail = _memory_available_B()
    cap = WORKERS_PER_CORE_MAX * cores
    why = f"{cores} core(s), at most {WORKERS_PER_CORE_MAX} single-threaded workers a core"
    if avail is not None and avail // WORKER_MEMORY_B < cap:
        cap = int(avail // WORKER_MEMORY_B)
        why = f"{avail / 2**30:.1f} GiB available at {WORKER_MEMORY_B / 2**20:.0f} MiB a worker"
    return max(1, cap), why


def _scheduler_address(scheduler: str) -> str:
    """The address of --scheduler: the argument itself (tcp://host:port) or the "address"
    of a scheduler file; InputError for a file that is not one."""
    path = Path(scheduler)
    if path.is_file():
        try:
            info = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(
                f"--scheduler: {path} is not a Dask scheduler file (JSON with the scheduler's "
                f"address, written by `dask scheduler --scheduler-file`): {exc}"
            ) from None
        address = info.get("address") if isinstance(info, dict) else None
        if not isinstance(address, str) or not address:
            raise InputError(f'--scheduler: {path} holds no scheduler "address"')
        return address
    if ":" not in scheduler:
        raise InputError(
            f"--scheduler: expected a scheduler address (tcp://host:port) or a scheduler "
            f"file, got {scheduler!r} (no such file)"
        )
    return scheduler


def _connect(address: str):
    """A client of the scheduler at address, or a one-line InputError when none answers there
    within SCHEDULER_TIMEOUT_S: nothing listening, or another service on the port (whose
    reply Dask may read as a frame length, or never finish the handshake: the attempt runs
    in a daemon thread with a deadline of its own)."""
    import logging
    import threading

    from dask.distributed import Client

    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # its tracebacks of a failed handshake: one line below
    got: dict[str, Any] = {}

    def attempt() -> None:
        try:
            client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except BaseException as exc:  # noqa: BLE001 - reported below, in one line
            got["error"] = exc
            return
        got["client"] = client
        if got.get("abandoned"):  # it answered after the deadline: nobody will use it
            client.close()

    worker = threading.Thread(target=attempt, name="radopt-scheduler-connect", daemon=True)
    try:
        worker.start()
        worker.join(SCHEDULER_TIMEOUT_S + 5.0)
    finally:
        quiet.setLevel(level)
    got["abandoned"] = True
    if "client" in got and not worker.is_alive():
        return got["client"]
    exc = got.get("error")
    if exc is None:
        why = "it accepted the connection but never completed Dask's handshake"
    else:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        why = f"{type(exc).__name__}: {first[:200]}"
    raise InputError(
        f"--scheduler: no Dask scheduler answered at {address} within {SCHEDULER_TIMEOUT_S} s "
        f"({why})"
    )


def open_client(workers: int | None = None, scheduler: str | None = None):
    """(client, cluster or None): a LocalCluster of single-threaded worker processes (one per
    core unless workers, capped by `workers_cap`), or a client of the scheduler at an address
    (tcp://host:port) or in a scheduler file (``dask scheduler --scheduler-file F``)."""
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return _connect(_scheduler_address(scheduler)), None
    n = workers or os.cpu_count() or 1
    if not (isinstance(n, int) and 1 <= n <= 512):
        raise InputError(f"--workers: must be a whole number in 1 .. 512, got {workers!r}")
    cap, why = workers_cap()
    if n > cap:
        asked = f"--workers {n}" if workers else f"{n} workers (one per core)"
        logger.warning("%s: capped at %d (%s)", asked, cap, why)
        n = cap
    env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **_worker_env()}
    # Dask's default MALLOC_TRIM_THRESHOLD_ = 64 KiB makes glibc hand memory back to the OS
    # on nearly every free: with it, the same runs flown in a plain process took 15-20 %
    # longer (CasADi allocates and frees often). glibc's own policy instead.
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,  # logging.ERROR: the workers' chatter stays out of the terminal
        )
    return Client(cluster), cluster


def read_spec_file(spec_file: Path) -> dict:
    """A campaign folder's campaign.json, or an InputError naming the file and what is wrong
    (not JSON, not an object, no fingerprint or spec)."""
    try:
        data = json.loads(spec_file.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{spec_file}: cannot read the campaign's definition: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{spec_file}: damaged, not JSON ({exc.msg} at line {exc.lineno}, column "
            f"{exc.colno}); restore it, or run the campaign into a new --out"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("spec"), dict):
        raise InputError(f'{spec_file}: not a campaign definition (no "spec" object)')
    return data


def _prepare(spec: CampaignSpec, out: Path, resume: bool) -> dict[int, dict]:
    spec_file = out / SPEC_NAME
    fp = spec.fingerprint()
    if not spec_file.is_file() and (out / "summary.json").is_file():
        raise InputError(
            f"{'--resume: ' if resume else ''}{out}: holds the outputs of another command "
            f"(summary.json without {SPEC_NAME}); a campaign goes into its own --out"
        )
    if spec_file.is_file():
        old = read_spec_file(spec_file)
        if not resume:
            raise InputError(
                f"{out}: holds a campaign already ({SPEC_NAME}); pass --resume to continue "
                f"it or choose another --out"
            )
        if old.get("fingerprint") != fp:
            raise InputError(
                f"{out}: --resume needs the same campaign: its scenario, controller, seed, "
                f"duration or dispersions differ from {SPEC_NAME} (only runs may change)"
            )
    elif resume:
        logger.warning("%s: nothing to resume (no %s); starting the campaign", out, SPEC_NAME)

    write_json(
        spec_file,
        {
            "fingerprint": fp,
            "scenario_sha256": file_sha256(spec.scenario),
            "spec": spec.to_json(),
            "provenance": provenance(list(spec.input_files), spec.seed),
        },
    )
    return read_rows(out / TABLE_NAME) if resume else {}


def _error_row(spec: CampaignSpec, run_id: int, exc: BaseException) -> dict:
    return {
        "run_id": run_id,
        "seed": run_seed(spec, run_id),
        "status": "error",
        "error": f"{type(exc).__name__}: {exc} (the task did not return: lost worker?)",
    }


def run_campaign(
    spec: CampaignSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    plots: bool = True,
    client=None,
) -> CampaignResult:
    """Fly every run of the campaign on Dask and write its table, logs, report and plots.

    workers: local worker processes (default one per core); scheduler: run on that Dask
    scheduler instead (address or scheduler file); client: an existing
    dask.distributed.Client to use (left open). resume: skip the runs already in
    out_dir/runs.parquet (the campaign must be the same, runs excepted).
    """

    out = Path(out_dir)
    t_start = time.perf_counter()
    with locked_out_dir(out):
        rows = _prepare(spec, out, resume)
        resumed = len(rows)
        todo = [i for i in range(spec.runs) if i not in rows]
        validate_draws(spec, todo)
        cols = columns(dispersion_columns(spec), spec.sample_columns())
        table = out / TABLE_NAME
        logf = (out / LOG_NAME).open("a", buffering=1)
        own = client is None
        cluster = None
        try:
            _event(logf, "start", runs=spec.runs, todo=len(todo), resumed=len(rows))
            if todo:
                if client is None:
                    client, cluster = open_client(workers, scheduler)
                _event(logf, "cluster", scheduler=str(client.scheduler.address), workers=_n(client))
                _run_all(spec, client, todo, rows, table, cols, logf, progress)
            write_table(table, rows, cols)
            rows = read_rows(table)  # every column in every row, as a reader sees them
            worst = _worst(spec, rows)
            # full logs: the worst runs, and the runs whose plant failed (a raised run's log
            # is its traceback, in failed/)
            logs = {i: out / "worst" / f"run_{i:05d}" for i in worst}
            broken = [i for i in sorted(rows) if rows[i].get("status") == "plant_failed"]
            logs.update({i: out / "failed" / f"run_{i:05d}" for i in broken[:FAILED_LOGS_MAX]})
            if logs and client is None:
                client, cluster = open_client(workers, scheduler)
            mismatch = _replay_logged(spec, client, logs, rows, logf) if logs else []
            _write_failed(out, rows)
        except KeyboardInterrupt:
            write_table(table, rows, cols)
            _event(logf, "interrupted", done=len(rows))
            # the summary matches the table: the runs done so far, marked interrupted (an
            # old summary.json of a resumed campaign must not stand beside a longer table)
            report = campaign_report(
                spec, rows, table, time.perf_counter() - t_start, n_new=len(rows) - resumed
            )
            report.update(status="interrupted", worst_runs=[], replay_mismatch=[])
            if plots:
                report["figures"] = []
            write_json(out / "summary.json", report)
            raise
        finally:
            if client is not None and own:
                client.close()
            if cluster is not None:
                cluster.close()
            logf.close()
        wall = time.perf_counter() - t_start
        report = campaign_report(spec, rows, table, wall, n_new=len(todo))
        report["status"] = "complete"
        report["worst_runs"] = worst
        report["replay_mismatch"] = mismatch
        if plots:
            from radopt.campaign.plots import plot_campaign

            report["figures"] = [str(p) for p in plot_campaign(spec, rows, out / "figures")]
        write_json(out / "summary.json", report)
    return CampaignResult(report, out, rows)


def _n(client) -> int:
    try:
        return len(client.scheduler_info()["workers"])
    except Exception:  # noqa: BLE001 - information only
        return 0


def _event(logf, kind: str, **kw: Any) -> None:
    logf.write(json.dumps(json_safe({"t": time.time(), "event": kind, **kw})) + "\n")


def _run_all(spec, client, todo, rows, table, cols, logf, progress) -> None:
    from dask.distributed import as_completed

    tag = spec.fingerprint()[:10]
    futs = {
        client.submit(run_row, spec, i, key=f"radopt-run-{tag}-{i}", pure=False, retries=1): i
        for i in todo
    }
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc=f"campaign {spec.name}", file=sys.stderr, disable=None)
    last = time.monotonic()
    try:
        for fut in as_completed(futs):
            i = futs[fut]
            try:
                row = fut.result()
            except Exception as exc:  # noqa: BLE001 - the run is recorded as failed
                row = _error_row(spec, i, exc)
            rows[i] = row
            _event(logf, "run", run_id=i, status=row.get("status"), wall_s=row.get("wall_s"))
            if time.monotonic() - last >= WRITE_EVERY_S:
                write_table(table, rows, cols)
                last = time.monotonic()
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for f in futs:
            f.cancel()


def ranking_metric(spec: CampaignSpec) -> str:
    """The metric runs are ranked by (worst first): the first requirement's (for a pointing
    index, its per-run column where there is one, else that axis's RMS), else pointing."""

    if not spec.requirements:
        return "pointing_rms_arcsec"
    q = spec.requirements[0]
    if q.index is None:
        return str(q.metric)
    axis, index, w = q.series
    windowed = index in ("RPE", "RKE", "MPE", "MKE")
    col = f"pointing.{axis}.{index}_arcsec" + (f".{w:g}" if windowed and w is not None else "")
    return col if col in METRICS else f"pointing.{axis}.rms_arcsec"


def _worst(spec: CampaignSpec, rows: dict) -> list[int]:
    m = ranking_metric(spec)
    ok = [(r[m], i) for i, r in rows.items() if r.get(m) is not None and math.isfinite(r[m])]
    return [i for _, i in sorted(ok, reverse=True)[: spec.keep_worst]]


def _replay_logged(spec, client, logs: dict[int, Path], rows, logf) -> list[dict]:
    """Re-fly runs with full logs into their folders (run id -> folder); list any metric that
    differs from the table (there should be none: a run is a function of its seed)."""

    futs = {client.submit(replay_files, spec, i, pure=False): i for i in logs}
    mismatch = []
    for fut, i in futs.items():
        try:
            files = fut.result()
        except Exception as exc:  # noqa: BLE001 - the table stands; the logs are extra
            logger.warning("campaign: replay of run %d failed: %s", i, exc)
            continue
        d = logs[i]
        d.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (d / name).write_bytes(data)
        summary = json.loads(files["summary.json"])
        for k, v in metrics_of(summary).items():
            if k not in TIMING and v != rows[i].get(k):
                mismatch.append({"run_id": i, "metric": k, "table": rows[i].get(k), "replay": v})
        _event(logf, "logged", run_id=i, dir=str(d))
    return mismatch


def _write_failed(out: Path, rows: dict) -> None:
    for i, r in rows.items():
        if r.get("status") in FAILED:
            d = out / "failed"
            d.mkdir(exist_ok=True)
            (d / f"run_{i:05d}.txt").write_text(f"run {i} ({r.get('status')}):\n{r.get('error')}\n")


def campaign_report(spec: CampaignSpec, rows: dict, table: Path, wall_s: float, n_new: int) -> dict:
    """The --json report: counts, metric statistics, requirements, throughput."""

    runs = [rows[i] for i in sorted(rows)]
    done = [r for r in runs if r.get("status") not in FAILED]
    metrics = {m: statistics([r.get(m) for r in done]) for m in METRICS}
    reqs = []
    for q in spec.requirements:
        if q.index is not None:
            reqs.append(_index_requirement(q, runs))
            continue
        v = requirement_value([r.get(q.metric) for r in runs], q.quantile)
        reqs.append(
            {
                "metric": q.metric,
                "max": q.max,
                "quantile": q.quantile,
                "value": v,
                "passed": v is not None and q.max is not None and v <= q.max,
            }
        )
    return {
        "runs": len(runs),
        "completed": len(done),
        "failed": len(runs) - len(done),
        "results": str(table),
        "metrics": {m: s for m, s in metrics.items() if m not in TIMING or s["mean"] is not None},
        "requirements": reqs,
        "pointing": pointing_statistics(spec, runs),
        "wall_s": wall_s,
        "runs_per_s": n_new / wall_s if wall_s > 0 else None,
    }


def _index_requirement(q, runs: list[dict]) -> dict:
    v = index_value(runs, sample_column(*q.series), q.level, q.interpretation)
    axis, index, w = q.series
    return {
        "index": index,
        "axis": axis,
        "window_s": w,
        "level": q.level,
        "interpretation": q.interpretation,
        "max_arcsec": q.max_arcsec,
        "value": v,
        "passed": v is not None and v <= q.max_arcsec,
    }


def pointing_statistics(spec: CampaignSpec, runs: list[dict]) -> dict:
    """Each kept index series under the three interpretations at 99.73 % (and each pointing
    requirement's level), arcsec: {"level": ..., "<axis> <index>[(<w> s)]": {...}}."""

    levels = sorted({0.9973, *(q.level for q in spec.requirements if q.index is not None)})
    out: dict = {"levels": levels}
    for axis, index, w in spec.sample_series():
        col = sample_column(axis, index, w)
        name = f"{axis} {index}" + ("" if w is None else f"({w:g} s)")
        out[name] = {
            f"{lv:g}": {i: index_value(runs, col, lv, i) for i in INTERPRETATIONS} for lv in levels
        }
    return out


def replay(out_dir: str | Path, run_id: int, dest: str | Path | None = None) -> dict:
    """Re-fly one run of a campaign exactly (same seed, same dispersed values) with full logs
    and plots into dest (default DIR/replay/run_NNNNN); its metrics beside the table's row."""

    out = Path(out_dir)
    spec_file = out / SPEC_NAME
    if not spec_file.is_file():
        raise InputError(f"{out}: not a campaign folder (no {SPEC_NAME})")
    data = read_spec_file(spec_file)
    try:
        spec = CampaignSpec.from_json(data["spec"])
    except (InputError, TypeError) as exc:
        raise InputError(f'{spec_file}: its "spec" is not a campaign\'s: {exc}') from None
    if spec.fingerprint() != data.get("fingerprint"):
        stored = data.get("scenario_sha256")
        now = file_sha256(spec.scenario)
        if stored is not None and stored != now:
            why = f"the scenario file {spec.scenario} changed since the campaign ran"
        elif stored is not None:
            why = (
                f"{spec_file} was edited since the campaign ran (its spec no longer matches "
                "its fingerprint)"
            )
        else:
            why = (
                f"the scenario file {spec.scenario} changed or {spec_file} was edited since "
                "the campaign ran"
            )
        raise RadoptError(f"{out}: {why}; a replay would not fly the same run")
    rows = read_rows(out / TABLE_NAME)
    if isinstance(run_id, bool) or not isinstance(run_id, int) or run_id not in rows:
        known = f"0 .. {spec.runs - 1}" if rows else "none yet"
        raise InputError(f"RUN_ID: no run {run_id!r} in {out / TABLE_NAME} (runs: {known})")
    dest = Path(dest) if dest is not None else out / "replay" / f"run_{run_id:05d}"
    with single_threaded():
        sc, run, _ = fly(spec, run_id, out_dir=dest)
    row = rows[run_id]
    got = {**applied_columns(spec, sc), **metrics_of(run.summary)}
    diff = {
        k: {"table": row.get(k), "replay": v}
        for k, v in got.items()
        if k not in TIMING and v != row.get(k)
    }
    return {
        "run_id": run_id,
        "out": str(dest),
        "matches_table": not diff,
        "differences": diff,
        "metrics": {k: v for k, v in metrics_of(run.summary).items() if k not in TIMING},
    }
