"""Values every checker returns: a :class:`Counterexample` (a real disagreement) inside a
:class:`Verdict` (what was checked, with which parameters, how much, and the outcome)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from clare.verify.sul import Start


@dataclass(frozen=True)
class Counterexample:
    """A word on which the system under test and the spec DFA disagree.

    ``word[t]`` is the set of events true at step t (t = 0 .. len-1). ``step`` is the number of
    events read when the decoded outputs first differ (0: right after initialisation, before any
    event); the word ends there. ``expected`` is the spec's state, ``got`` the system's decoded
    output; ``path`` is the spec's state sequence (``step + 1`` names, start first). ``confirmed``
    says the disagreement was reproduced by re-running the word alone on the system itself.
    """

    word: tuple[frozenset[str], ...]
    step: int
    expected: str
    got: str
    path: tuple[str, ...]
    start: Start | None = None
    method: str = ""
    confirmed: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "word": [sorted(s) for s in self.word],
            "step": self.step,
            "expected": self.expected,
            "got": self.got,
            "path": list(self.path),
            "start": None if self.start is None else self.start.to_dict(),
            "method": self.method,
            "confirmed": self.confirmed,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Counterexample:
        start = d.get("start")
        return cls(
            word=tuple(frozenset(s) for s in d["word"]),
            step=int(d["step"]),
            expected=d["expected"],
            got=d["got"],
            path=tuple(d["path"]),
            start=None if start is None else Start(start["state"], start.get("sentence")),
            method=d.get("method", ""),
            confirmed=bool(d.get("confirmed", False)),
        )

    def describe(self, max_steps: int = 24) -> str:
        """One line: where it started (with the sentence, if any), the word, and the two outputs.
        Runs of one event set print once with their count (``{a}*37``), so the printed word is
        exactly the word that replays; a word of more than ``max_steps`` such tokens shows its
        first and last ones only (the whole word is in ``to_dict``, so in certificates and
        ``--json``); 0 shows every token."""
        if self.start is None:
            where = "initial state"
        elif self.start.sentence is None:
            where = f"NL init at {self.start.state!r}"
        else:
            where = f"NL init at {self.start.state!r} from {self.start.sentence!r}"
        fmt = format_word(self.word)
        if max_steps and len(fmt) > max_steps:
            head, tail = max_steps * 2 // 3, max_steps - max_steps * 2 // 3
            hidden = sum(_count(t) for t in fmt[head : len(fmt) - tail])
            fmt = [*fmt[:head], f"... ({hidden} more steps) ...", *fmt[-tail:]]
        steps = " ".join(fmt) or "(empty word)"
        return (
            f"from {where}, after {self.step} step(s) {steps}: "
            f"spec is in {self.expected!r}, tracker decodes {self.got!r}"
        )


def _count(token: str) -> int:
    return int(token.rsplit("*", 1)[1]) if token.endswith(tuple("0123456789")) else 1


def format_word(word: tuple[frozenset[str], ...]) -> list[str]:
    """Tokens of a word: ``{a,b}`` per step, a run of k equal steps as ``{a,b}*k``."""
    out: list[str] = []
    i = 0
    while i < len(word):
        j = i
        while j < len(word) and word[j] == word[i]:
            j += 1
        token = "{" + ",".join(sorted(word[i])) + "}"
        out.append(token if j - i == 1 else f"{token}*{j - i}")
        i = j
    return out


@dataclass(frozen=True)
class Verdict:
    """The outcome of one checker: ``counterexample`` is None when the check passed."""

    method: str
    parameters: dict[str, Any]
    counts: dict[str, Any]
    counterexample: Counterexample | None
    statement: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.counterexample is None

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "parameters": self.parameters,
            "counts": self.counts,
            "passed": self.passed,
            "statement": self.statement,
            "counterexample": None if self.counterexample is None
            else self.counterexample.to_dict(),
            **({"extra": self.extra} if self.extra else {}),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Verdict:
        """The inverse of :meth:`to_dict` (``passed`` follows from the counterexample)."""
        cex = d.get("counterexample")
        return cls(d["method"], dict(d.get("parameters", {})), dict(d.get("counts", {})),
                   None if cex is None else Counterexample.from_dict(cex),
                   d.get("statement", ""), dict(d.get("extra", {})))
