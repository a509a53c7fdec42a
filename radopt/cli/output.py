"""What the commands print: JSON on stdout whole or not at all, numbers for the text output,
where an interrupted run's results went."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from radopt.jsonio import json_text, write_json


def emit_json(obj: Any) -> None:
    """Print obj as one JSON object: serialised whole first, so it is all there or not at all."""
    sys.stdout.write(json_text(obj) + "\n")


def fmt(v: Any, spec: str = ".4g", scale: float = 1.0) -> str:
    """A number for the text output, or "n/a" when the run has none (None, non-finite)."""
    if v is None or not math.isfinite(v):
        return "n/a"
    return format(v * scale, spec)


def interrupted(exc: BaseException, note: str) -> None:
    """Attach where the partial results went; main() prints it with the interruption."""
    exc.radopt_note = note  # type: ignore[attr-defined]


def add_to_summary(path: Any, extras: dict) -> None:
    """Merge extras into a summary.json the library wrote (written whole again)."""

    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    d.update(extras)
    write_json(path, d)
