"""Words: finite sequences of steps, each step the set of events true in it.

Two spellings, used by the CLI and by every JSON artifact:

- JSON: a list of steps, each a sorted list of event names: ``[["found_flag"], [], ["on_base"]]``.
- text (``clare trace``): steps separated by ``;``, events in a step by ``,``; ``-`` (or nothing)
  is a step in which no event holds; the empty word is the empty string: ``found_flag;-;on_base``.

Text words are bounded like task files (:data:`MAX_WORD_STEPS` steps, :data:`MAX_WORD_CHARS`
characters; both checked before the text is split, so an oversized word costs no memory), and
every comma must separate two event names (``a,,b`` and ``,`` are errors, not empty steps).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from clare.errors import LimitExceeded, SerializationError, UsageError
from clare.suggest import did_you_mean

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

#: most steps in a text word (raise it with ``--max-word-steps`` where a command offers it).
MAX_WORD_STEPS = 10_000
#: most characters in a text word (1 MiB, the task-file limit).
MAX_WORD_CHARS = 1 << 20

Word = list[frozenset[str]]


def to_json(word: Iterable[Iterable[str]]) -> list[list[str]]:
    """A word as a JSON-friendly list of sorted event-name lists."""
    return [sorted(step) for step in word]


def from_json(data: object) -> Word:
    """Inverse of :func:`to_json`; raises :class:`SerializationError` on anything else."""
    if not isinstance(data, list) or not all(
        isinstance(step, list) and all(isinstance(e, str) for e in step) for step in data
    ):
        raise SerializationError(f"a word is a list of lists of event names, got {data!r}")
    return [frozenset(step) for step in data]


def format_word(word: Iterable[Iterable[str]]) -> str:
    """The text spelling (see module docstring)."""
    return ";".join(",".join(sorted(step)) or "-" for step in word)


def _shown(text: str) -> str:
    return repr(text) if len(text) <= 60 else repr(text[:57] + "...")


def parse_word(text: str, events: Iterable[str] | None = None, *,
               max_steps: int = MAX_WORD_STEPS) -> Word:
    """Parse the text spelling; whitespace around names is ignored.

    Every name must be an identifier; with ``events``, also one of them (a misspelling gets a
    did-you-mean hint). Bad words raise :class:`UsageError` (they come from a command line), a
    word over :data:`MAX_WORD_CHARS` characters or ``max_steps`` steps :class:`LimitExceeded`.
    """
    if len(text) > MAX_WORD_CHARS:
        raise LimitExceeded(f"a word of {len(text)} characters; at most {MAX_WORD_CHARS}")
    if not text.strip():
        return []
    n_steps = text.count(";") + 1
    if n_steps > max_steps:
        raise LimitExceeded(f"a word of {n_steps} steps; at most {max_steps}",
                            hint="pass --max-word-steps N for longer words")
    known = None if events is None else tuple(events)
    hint = "steps are separated by ';', events by ',', '-' is a step with none"
    steps = []
    for i, part in enumerate(text.split(";"), 1):
        names = [e.strip() for e in part.split(",")]
        if names == [""] or names == ["-"]:
            steps.append(frozenset())
            continue
        if "" in names:
            raise UsageError(f"step {i} of word {_shown(text)} has an empty event name "
                             f"({part.strip()!r})", hint=hint)
        if "-" in names:
            raise UsageError(f"step {i} of word {_shown(text)} mixes '-' (no event) with "
                             f"events ({part.strip()!r})", hint=hint)
        for name in names:
            if not _NAME.match(name):
                raise UsageError(
                    f"{_shown(name)} is not an event name (in word {_shown(text)})", hint=hint)
            if known is not None and name not in known:
                suggestion = did_you_mean(name, known) or "the events are " + ", ".join(known)
                raise UsageError(f"unknown event {_shown(name)} in word {_shown(text)}",
                                 hint=suggestion)
        steps.append(frozenset(names))
    return steps
