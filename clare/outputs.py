"""Writing outputs: check that a path can be written *before* the work, then write atomically.

Every command that writes a file (a task file, a certificate, a model, a transcript's neighbour)
goes through here, so that

* a bad output path (a directory, a read-only folder, a file in the way of a folder) is a usage
  error before anything is computed or paid for (:func:`check_writable`), and
* a crash or a full disk never leaves half a file: the content goes to a temporary file in the
  same folder, is flushed to disk, and replaces the target by one ``os.replace`` (atomic on POSIX
  and Windows). Readers see the old file or the new one, never a mix.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from clare.errors import UsageError


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def check_writable(path: str | Path, *, what: str = "output", force: bool = True) -> Path:
    """``path`` as a :class:`Path` if a file can be written there; :class:`UsageError` if not.

    The file may exist (unless ``force`` is false) but must not be a directory; missing parent
    folders are fine if they can be created (the nearest existing ancestor is a writable folder).
    Nothing is created."""
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise UsageError(f"the {what} path {str(path)!r} does not name a file")
    if p.is_dir():
        raise UsageError(f"the {what} {p} is a directory", hint="give a file name")
    if p.exists():
        if not force:
            raise UsageError(f"{p} exists", hint="pass --force to overwrite it")
        if not os.access(p, os.W_OK):
            raise UsageError(f"cannot write the {what} {p}: permission denied")
    base = _nearest_existing(p.parent if str(p.parent) else Path("."))
    if not base.is_dir():
        raise UsageError(f"cannot write the {what} {p}: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write the {what} {p}: {base} is not writable")
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path, *, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically, on an
    exception it is removed (``path`` is left as it was). Parent folders are created."""
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as err:
        raise UsageError(f"cannot write the {what} {p}: {err.strerror or err}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        # mkstemp makes the file 0600; give it the mode a plain open() would have
        mode = p.stat().st_mode & 0o7777 if p.exists() else 0o666 & ~_umask()
        os.chmod(tmp_path, mode)
        yield tmp_path
        _fsync(tmp_path)
        os.replace(tmp_path, p)
    except OSError as err:
        tmp_path.unlink(missing_ok=True)
        raise UsageError(f"cannot write the {what} {p}: {err.strerror or err}") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_bytes(path: str | Path, data: bytes, *, what: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically (module docstring)."""
    with atomic_path(path, what=what) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str, *, what: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (module docstring)."""
    return write_bytes(path, text.encode("utf-8"), what=what)


def write_with(path: str | Path, writer: Callable[[Path], object], *,
               what: str = "output") -> Path:
    """Atomically write ``path`` with ``writer(tmp_path)`` (for libraries that write files
    themselves, e.g. safetensors' ``save_file``)."""
    with atomic_path(path, what=what) as tmp:
        writer(tmp)
    return Path(path)
