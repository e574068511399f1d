"""numpy's BLAS on a fixed number of threads for a block (thread-local, restored after).

OpenBLAS runs even a single robot's matrix-vector product (1408 x 385) on its thread pool; with
torch stepping in between (the export's one-robot parity check, on this project's loaded 2-core
machine) the numpy engine's step took ~13 ms, against ~2 ms per torch + numpy step pair once
pinned to one thread (docs/benchmarks.md, *Export and runtime*). The numpy engine and policy
therefore run their products through :func:`on_threads` (or :func:`blas_threads`), which use
OpenBLAS's ``openblas_set_num_threads_local`` (OpenBLAS >= 0.3.27; it returns the previous
count) from the library numpy loaded. Where that function is not found (another BLAS) it does
nothing.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from typing import TypeVar

import numpy as np

T = TypeVar("T")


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


def on_threads(n: int, fn: Callable[..., T], *args: object) -> T:
    """``fn(*args)`` with numpy's BLAS on ``n`` threads in this thread, the count restored after
    when it differed: :func:`blas_threads` as a plain call, for the runtime's hot paths (one
    robot's step is tens of microseconds; a generator-based context costs a few)."""
    set_local = _set_local()
    if set_local is None:
        return fn(*args)
    prev = set_local(n)
    try:
        return fn(*args)
    finally:
        if prev != n:
            set_local(prev)
