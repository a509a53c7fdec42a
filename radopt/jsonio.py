"""JSON that a user can reopen: no NaN or inf, and files written whole or not at all.

Every summary.json and every ``--json`` object goes through here (the CLI and the library's
writers alike).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

__all__ = ["json_safe", "json_text", "write_json"]


def json_safe(obj: Any) -> Any:
    """obj with NumPy values made plain and non-finite floats replaced by None.

    The results' to_dict() already say null plus a flag where a figure may be infinite (e.g.
    condition_number); this is the safety net: a dict entry that is still non-finite becomes
    null with "<key>_nonfinite": "inf" | "-inf" | "nan" beside it; in a list, null.
    """
    if isinstance(obj, dict):
        out: dict = {}
        for k, v in obj.items():
            sv = json_safe(v)
            out[k] = sv
            if sv is None and v is not None:  # a non-finite number was replaced
                flag = f"{k}_nonfinite"
                if flag not in obj:
                    out[flag] = str(float(v)).lower()
        return out
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):  # NumPy array or scalar
        return json_safe(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: Any) -> str:
    """obj as indented, strict JSON (json_safe first)."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def write_json(path: Any, obj: Any) -> Path:
    """Write obj as JSON to path whole or not at all (a temporary file renamed into place)."""
    path = Path(path)
    text = json_text(obj)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text + "\n")
        os.replace(tmp, path)
    except BaseException:  # an interrupt or a full disk: no half file left beside the old one
        tmp.unlink(missing_ok=True)
        raise
    return path
