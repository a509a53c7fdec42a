"""The campaign table: one row per run in DIR/runs.parquet, written whole after each run.

Rows are kept sorted by run id; the file is replaced atomically (written beside, then
renamed), so a campaign killed at any moment leaves a readable table of the runs it finished.
Columns: run_id, seed, status, error, the dispersed values as applied (radopt.campaign.apply),
every metric (radopt.campaign.metrics.METRICS), setup_s, wall_s, worker.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from radopt.campaign.metrics import METRICS, SAMPLE_PREFIX

TABLE_NAME = "runs.parquet"
HEAD = ("run_id", "seed", "status", "error")
TAIL = ("setup_s", "wall_s", "worker")


def columns(dispersion_cols: list[str], sample_cols: list[str] = ()) -> list[str]:
    """Every column of a campaign's table, in order (sample series last)."""

    return [*HEAD, *dispersion_cols, *METRICS, *TAIL, *sample_cols]


def _schema(cols: list[str]):
    import pyarrow as pa

    kinds = {
        "run_id": pa.int64(),
        "seed": pa.int64(),
        "status": pa.string(),
        "error": pa.string(),
        "worker": pa.string(),
        "failures": pa.string(),
        "failures.count": pa.int64(),
    }

    def kind(c: str):
        if c.startswith(SAMPLE_PREFIX):  # a run's index samples, arcsec
            return pa.list_(pa.float32())
        return kinds.get(c, pa.float64())

    return pa.schema([(c, kind(c)) for c in cols])


def write_table(path: str | Path, rows: dict[int, dict[str, Any]], cols: list[str]) -> Path:
    """Write rows (by run id) to path, sorted by run id, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    ordered = [rows[k] for k in sorted(rows)]
    data = {c: [r.get(c) for r in ordered] for c in cols}
    table = pa.table(data, schema=_schema(cols))
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_rows(path: str | Path) -> dict[int, dict[str, Any]]:
    """The rows of a campaign table by run id (empty if the file does not exist).

    The file is read whole through one open: a running campaign replaces it (write_table), and
    a reader that opened it twice (metadata, then pages) could mix the old and the new file.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return {}
    return {int(r["run_id"]): r for r in pq.read_table(pa.BufferReader(data)).to_pylist()}
