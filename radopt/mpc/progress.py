"""The closed-loop progress bar (tqdm on stderr), started before the controller is built.

tqdm draws nothing on a terminal that reports no size (0 x 0: a pty under `script` with no
real terminal behind it, some CI runners): it takes the 0 rows as "no room for the bar".
`progress_bar` gives such a terminal 80 x 24.
"""

from __future__ import annotations

import os
import sys
from typing import Any

FALLBACK_COLUMNS, FALLBACK_ROWS = 80, 24


def _terminal_has_size(stream: Any) -> bool:
    try:
        size = os.get_terminal_size(stream.fileno())
    except (OSError, ValueError, AttributeError):  # not a terminal, or not a real file
        return True  # let tqdm decide (it disables itself off a terminal: disable=None)
    return size.columns > 0 and size.lines > 0


def progress_bar(total: int, desc: str, stream: Any = None):
    """A tqdm bar on stream (default stderr); off when stream is not a terminal (CI logs)."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    size: dict[str, Any] = {}
    if not _terminal_has_size(stream):
        size = {"ncols": FALLBACK_COLUMNS, "nrows": FALLBACK_ROWS}
    # disable=None: no bar when the stream is not a terminal (CI logs stay readable)
    return tqdm(total=total, desc=desc, leave=False, file=stream, disable=None, **size)
