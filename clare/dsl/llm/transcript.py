"""Transcripts: every exchange with the LLM as JSON lines, beside the output (never the key).

Format ``clare.transcript/1``, one JSON object per line, each with a ``type``:

* ``session``: what was asked (command, instruction, environment and its hash, expectations,
  options) and of whom (``backend.describe()``: base URL without credentials, model; never a key).
* ``exchange``: one request and its answer: ``attempt``, the full ``messages`` sent,
  ``prompt_hash`` and ``loose_hash`` (the replay keys), ``answer``, ``elapsed_s``, ``http`` (each
  try: status, wait), ``usage``, then what clare made of it: ``code`` (the extracted task text),
  ``diagnostics`` and ``ok``.
* ``error``: a backend failure (timeout, unreachable, HTTP error), with its kind and message.
* ``result``: how it ended: ``ok``, ``attempts``, ``output``, the last ``diagnostics``.

Every string is scrubbed of the secrets the writer was given (and of every long piece of them,
:func:`clare.dsl.llm.openai_compat.redact`) before it is written, so a key that a server echoes
back (in an error body, say) does not reach the disk either. Every record is strict JSON: lone
surrogates become U+FFFD and non-finite numbers ``null`` (:func:`~.openai_compat.clean_json`), so
what a hostile server sends cannot make a record unwritable.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from clare.dsl.llm.openai_compat import clean_json, redact
from clare.errors import SerializationError, UsageError

FORMAT = "clare.transcript/1"


def default_path(output: str | Path) -> Path:
    """``TASK.clare`` -> ``TASK.transcript.jsonl`` in the same folder."""
    out = Path(output)
    return out.with_name(out.stem + ".transcript.jsonl")


def _scrub(value: Any, secrets: Sequence[str]) -> Any:
    """``value`` as strict JSON (:func:`clean_json`) with every string scrubbed of ``secrets``."""
    value = clean_json(value)
    if not secrets:
        return value
    return _redact_all(value, secrets)


def _redact_all(value: Any, secrets: Sequence[str]) -> Any:
    if isinstance(value, str):
        return redact(value, secrets)
    if isinstance(value, dict):
        return {redact(k, secrets): _redact_all(v, secrets) for k, v in value.items()}
    if isinstance(value, list):
        return [_redact_all(v, secrets) for v in value]
    return value


class Transcript:
    """Writes records to a JSONL file as they happen (flushed, so a crash keeps what was said)."""

    def __init__(self, path: str | Path, secrets: Iterable[str] = ()) -> None:
        self.path = Path(path)
        self.secrets = tuple(s for s in secrets if s)
        if self.path.is_dir():
            raise UsageError(f"the transcript {self.path} is a directory",
                             hint="give --transcript a file name")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("w", encoding="utf-8")
        except OSError as err:
            raise UsageError(f"cannot write transcript {self.path}: {err.strerror}") from None
        self.records: list[dict] = []

    def write(self, record: dict) -> None:
        clean = _scrub(record, self.secrets)
        line = json.dumps(clean, ensure_ascii=False, allow_nan=False) + "\n"
        self.records.append(clean)
        try:
            self._fh.write(line)
            self._fh.flush()
        except OSError as err:
            raise UsageError(f"cannot write transcript {self.path}: {err.strerror}") from None

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> Transcript:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class NullTranscript:
    """A transcript that keeps records in memory only (library use without a file)."""

    path = None

    def __init__(self) -> None:
        self.records: list[dict] = []

    def write(self, record: dict) -> None:
        self.records.append(record)

    def close(self) -> None:
        pass


def read(path: str | Path) -> Iterator[dict]:
    """The records of a transcript file, in order."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as err:
        raise UsageError(f"cannot read transcript {p}: {err.strerror}") from None
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as err:
            raise SerializationError(f"{p}:{i}: not a JSON line ({err})") from None
        if not isinstance(record, dict) or "type" not in record:
            raise SerializationError(f"{p}:{i}: a transcript record needs a 'type'")
        yield record
