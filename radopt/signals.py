"""SIGTERM ends a run like SIGINT, and interruptions survive solvers that swallow them.

The CLI turns SIGTERM into `Terminated`, a KeyboardInterrupt, so both signals take one path:
the run stops, writes a summary of what it did, and the CLI exits 130 (SIGINT) or 143
(SIGTERM). IPOPT under CasADi catches the KeyboardInterrupt raised in its callbacks and returns
"NonIpopt_Exception_Thrown" as if it had failed; `InterruptGuard` notes the signal around
such a call and raises the interruption again once the call has returned.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

EXIT_SIGINT = 130
EXIT_SIGTERM = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, delivered as an interruption (the CLI exits with 143)."""


_TAKEN: list[int] = []
"""SIGTERMs the CLI's handler has taken and not yet seen handled (the process's signal
state: one list, as there is one handler). Terminated raised inside C code that swallows it
(SWIG's conversion of a CasADi call, then a fallback catching the error) would otherwise be
lost, with later SIGTERMs ignored: check_terminated raises it again."""


def raise_terminated(signum: int, frame: FrameType | None) -> None:
    """Signal handler for SIGTERM: raise Terminated (later SIGTERMs are ignored meanwhile)."""
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # let the summary be written
    _TAKEN.append(signum)
    raise Terminated()


def check_terminated() -> None:
    """Raise Terminated if the CLI's handler took a SIGTERM whose exception did not reach
    its caller (a loop calls this once a step)."""
    if _TAKEN:
        raise Terminated()


def install_sigterm() -> Any:
    """Make SIGTERM raise Terminated; returns the previous handler (None if not possible)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    _TAKEN.clear()
    return signal.signal(signal.SIGTERM, raise_terminated)


def restore_sigterm(previous: Any) -> None:
    """Put back the handler install_sigterm replaced (the SIGTERM taken is handled)."""
    _TAKEN.clear()
    if previous is not None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, previous)


class InterruptGuard:
    """Around a call that swallows KeyboardInterrupt: note SIGINT/SIGTERM, re-raise after.

    Inside the block a signal still raises KeyboardInterrupt (which is what stops IPOPT);
    `reraise(partial)` then raises KeyboardInterrupt or Terminated with ``radopt_partial``
    set to what the caller knows of the interrupted work. Outside the main thread it does
    nothing.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum
        # the exception names its signal: if it escapes without passing through __exit__ (a
        # signal landing in __enter__ or __exit__ themselves), SIGTERM still ends as SIGTERM
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    def __enter__(self) -> InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                prev = signal.getsignal(sig)
                if prev is not signal.SIG_IGN and prev is not None:
                    self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, exc_type: type | None, *rest: object) -> None:
        for sig, prev in self._previous.items():
            signal.signal(sig, prev)
        self._previous = {}
        if exc_type is not None and self.signum is not None:
            # the interruption surfaced here, as itself or wrapped by C code that had it
            # raised inside a callback (NumPy's conversion of a CasADi matrix turns it into
            # SystemError): deliver it as its own signal
            self.reraise()

    def reraise(self, partial: dict | None = None) -> None:
        """Deliver the noted signal again to the handler the block started with (SIGTERM under
        the CLI raises Terminated, SIGINT KeyboardInterrupt; an uncaught SIGTERM ends the
        process as it would have), with ``radopt_partial`` on the exception."""
        if self.signum is None:
            return
        signum, self.signum = self.signum, None
        try:
            signal.raise_signal(signum)
        except KeyboardInterrupt as exc:
            exc.radopt_partial = partial or {}  # type: ignore[attr-defined]
            raise
        # the handler returned without raising: still stop the interrupted work
        exc2 = Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
        exc2.radopt_partial = partial or {}  # type: ignore[attr-defined]
        raise exc2


__all__ = [
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "InterruptGuard",
    "Terminated",
    "check_terminated",
    "deferred_signals",
    "stopped_summary",
    "install_sigterm",
    "raise_terminated",
    "restore_sigterm",
]


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT/SIGTERM back for the block and deliver them after it, to its own handler.

    For a few statements that must happen together (a log row written and the step counted):
    an interrupt between them would leave a log one row longer than its summary. Outside the
    main thread it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        prev = signal.getsignal(sig)
        if prev is not signal.SIG_IGN and prev is not None:
            previous[sig] = signal.signal(sig, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        for sig, prev in previous.items():
            signal.signal(sig, prev)
        if got:
            signal.raise_signal(got[0])


def stopped_summary(name: str, keys: tuple[str, ...], stage: str, partial: dict | None) -> dict:
    """The summary of a run stopped by a signal: its name, "status": "interrupted", every key
    of `keys` (null where the stop came before the value existed) and "stopped_in": `stage`.

    The same keys whatever the stage, so a reader never meets a KeyError for an early stop.
    """
    out: dict = {"name": name, "status": "interrupted", **dict.fromkeys(keys)}
    out.update({k: v for k, v in (partial or {}).items() if k in keys})
    out["stopped_in"] = stage
    return out
