"""The library's logger, ``logging.getLogger("radopt")``: errors and fallbacks are logged here.

A NullHandler keeps the library silent unless the application configures logging (e.g.
``logging.basicConfig(level=logging.INFO)``); the CLI still prints its one-line errors itself.
"""

from __future__ import annotations

import logging
import re as _re
import sys as _sys
import warnings as _warnings
from collections.abc import Callable as _Callable

logger = logging.getLogger("radopt")
logger.addHandler(logging.NullHandler())

__all__ = ["logger", "route_warnings_to_logger"]


# -- the CLI's one-line promise: third-party warnings go to the logger, not to stderr ------------

_CASADI_LINE = _re.compile(r"^CasADi - .*?\b(WARNING|ERROR)\b")


class _StderrFilter:
    """sys.stderr stand-in: CasADi's "CasADi - ... WARNING(...)" lines (its C++ core writes
    them through Python's sys.stderr) go to the radopt logger; everything else passes."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self._buf = ""
        self.captured = 0

    def write(self, text: str) -> int:
        if not self._buf and not text.startswith("CasADi"):
            return self._stream.write(text)
        self._buf += text
        while "\n" in self._buf:
            line, self._buf = self._buf.split("\n", 1)
            if _CASADI_LINE.match(line):
                self.captured += 1
                logger.warning("casadi: %s", line.split(" ", 3)[-1] if line else line)
            elif line:
                self._stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._buf:
            self._stream.write(self._buf)
            self._buf = ""
        self._stream.flush()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def route_warnings_to_logger() -> _Callable[[], None]:
    """Send Python warnings (cvxpy, SciPy, NumPy...) and CasADi's warning lines to the radopt
    logger instead of stderr; returns the function that puts things back (the CLI calls it
    on exit). A solve whose warnings matter says so in its own status (e.g. cvxpy's
    "optimal_inaccurate" is SolveStatus.INACCURATE)."""
    old_show, old_stderr = _warnings.showwarning, _sys.stderr

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        logger.warning("%s: %s (%s:%s)", category.__name__, message, filename, lineno)

    _warnings.showwarning = show
    filt = _StderrFilter(old_stderr)
    _sys.stderr = filt

    def restore() -> None:
        _warnings.showwarning = old_show
        if _sys.stderr is filt:
            filt.flush()
            _sys.stderr = old_stderr

    return restore
