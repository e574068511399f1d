"""numpy's BLAS on a fixed number of threads for a block (thread-local, restored after).

OpenBLAS runs even a single robot's matrix-vector product (1408 x 385) on its thread pool; with
torch stepping in between (the export's one-robot parity check, on this project's loaded 2-core
machine) the numpy engine's step took ~13 ms, against ~2 ms per torch + numpy step pair once
pinned to one thread (docs/benchmarks.md, *Export and runtime*). The numpy
engine therefore runs its products through :func:`blas_threads`, which uses OpenBLAS's
``openblas_set_num_threads_local`` (OpenBLAS >= 0.3.27; it returns the previous count) from the
library numpy loaded. Where that function is not found (another BLAS) it does nothing.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache

import numpy as np


@cache
def _set_local() -> Callable[[int], int] | None:
    candidates = []
    libs = os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs")
    candidates += sorted(glob.glob(os.path.join(libs, "*openblas*")))
    candidates.append(None)  # already loaded into the process (a system numpy)
    for path in candidates:
        try:
            lib = ctypes.CDLL(path)
            fn = lib.openblas_set_num_threads_local
        except (OSError, AttributeError):
            continue
        fn.argtypes, fn.restype = [ctypes.c_int], ctypes.c_int
        return fn
    return None


def available() -> bool:
    """Whether numpy's BLAS thread count can be set here."""
    return _set_local() is not None


@contextmanager
def blas_threads(n: int) -> Iterator[None]:
    """numpy's BLAS on ``n`` threads in this thread within the block."""
    fn = _set_local()
    if fn is None:
        yield
        return
    prev = fn(max(1, n))
    try:
        yield
    finally:
        fn(prev)
