"""BLAS and OpenMP thread pools held at one thread around small linear algebra.

On two cores a 2-thread OpenBLAS pool costs more to wake than a 100 x 100 product takes: the
fault filter's step took 9.6 ms with two threads and 1-2 ms with one (issue 21, measured
on hold_srp), and the structured NMPC's condensing likewise.
"""

from __future__ import annotations

import functools

__all__ = ["single_thread"]


@functools.lru_cache(maxsize=1)
def _threadpools():
    """The process's BLAS/OpenMP pools (found once: the search costs ~0.7 ms a call)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def single_thread():
    """Context that keeps BLAS/OpenMP on one thread for the linear algebra inside it."""
    return _threadpools().limit(limits=1)
