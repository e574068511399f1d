"""Ray, where clare uses it (``clare sweep``, ``clare train-policy --workers``): the import with
the install hint, and one session (a local Ray with N CPUs, or a running cluster) that is shut
down again only by whoever started it (a test or a caller that started Ray keeps it)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from clare.errors import ClareError, UsageError

INSTALL = "pip install 'clare[sweep]' (or pip install 'ray>=2.40,<3')"


def require_ray(what: str, alternative: str):
    """``import ray``, or a :class:`UsageError` (exit 2) saying ``what`` needs it, how to
    install it and ``alternative`` (what works without it)."""
    try:
        import ray
    except ImportError:
        raise UsageError(f"{what} on Ray, which is not installed",
                         hint=f"{INSTALL}; {alternative}") from None
    return ray


@contextmanager
def session(ray, address: str | None = None, cpus: int | None = None) -> Iterator[Any]:
    """Ray initialised for the block: the cluster at ``address`` (``auto``, ``HOST:PORT``,
    ``ray://...``), else a local Ray with ``cpus`` CPUs (default: every CPU). A Ray already
    initialised is used as it is and left running."""
    started = not ray.is_initialized()
    if started:
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                              "logging_level": "ERROR"}
        try:
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(num_cpus=cpus or os.cpu_count() or 1, **kw)
        except Exception as err:  # ray.init raises plain Exception (a timed-out startup)
            where = f"the Ray cluster at {address}" if address else "a local Ray"
            raise ClareError(f"could not start {where}: {err}",
                             hint="check the address (`ray status`)" if address else
                             "the machine may be overloaded: try again") from None
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()
