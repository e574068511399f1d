"""One way to run torch on a given number of threads for a block and restore the count after.

Every stage that sets torch's thread count (distillation, verification, simulation) goes through
:func:`torch_threads`, so none leaves the process's setting changed. Importing this module does
not import torch.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Within the block torch runs on ``max(1, n)`` threads; the previous count is restored
    after. Sets nothing when the count is already ``n`` (cheap on per-step paths)."""
    import torch

    saved = torch.get_num_threads()
    n = max(1, n)
    if saved != n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if saved != n:
            torch.set_num_threads(saved)
