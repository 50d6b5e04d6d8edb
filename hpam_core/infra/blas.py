"""Single-threaded BLAS around the solver's small dense linear algebra.

The KKT systems here are ~100 x 100: OpenBLAS threads only add synchronisation, and on a loaded
machine their spin-waits made one triangular solve cost 10 ms instead of 10 us. The limit is
taken once at the outermost call (sweeps contain many solves); the controller is built lazily
once, because scanning the loaded libraries costs ~0.3 ms.
"""

from __future__ import annotations

import contextlib
import functools
import threading

_depth = threading.local()


@functools.lru_cache(maxsize=1)
def _controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@contextlib.contextmanager
def single_thread_blas():
    depth = getattr(_depth, "n", 0)
    if depth:
        _depth.n = depth + 1
        try:
            yield
        finally:
            _depth.n = depth
        return
    _depth.n = 1
    try:
        with _controller().limit(limits=1, user_api="blas"):
            yield
    finally:
        _depth.n = 0
