"""Progress bars for long work (training, refinement, verification), one helper for every command.

Bars go to stderr, so stdout stays parseable (``--json``, summaries). They show when stderr is a
terminal, never with ``-q`` (:func:`set_quiet`, which the CLI calls for every command) and never
when a caller passes ``enabled=False``; ``CLARE_PROGRESS=1`` forces them on (logs, tests).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

_quiet = False


def set_quiet(quiet: bool) -> None:
    """Silence every bar of this process (``-q``)."""
    global _quiet
    _quiet = bool(quiet)


def is_quiet() -> bool:
    return _quiet


def enabled(requested: bool | None = None) -> bool:
    """Whether a bar shows: never when quiet; else ``requested``, or by default when stderr is a
    terminal (or ``CLARE_PROGRESS=1``)."""
    if _quiet or requested is False:
        return False
    if requested:
        return True
    return os.environ.get("CLARE_PROGRESS") == "1" or sys.stderr.isatty()


def new(total: float | None, desc: str, unit: str = "it", initial: float = 0,
        show: bool | None = None) -> Any:
    """A tqdm bar on stderr (what: ``desc``; how far: n of ``total`` ``unit``; ETA); the caller
    closes it. When it does not show (:func:`enabled`) it is a silent stand-in with the same
    methods."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=sys.stderr,
                dynamic_ncols=True, leave=False, disable=not enabled(show))


@contextmanager
def bar(total: float | None, desc: str, unit: str = "it", initial: float = 0,
        show: bool | None = None) -> Iterator[Any]:
    """:func:`new`'s bar, closed on exit."""
    b = new(total, desc, unit, initial, show)
    try:
        yield b
    finally:
        b.close()
