"""Certificates: what was checked, of which model against which automaton, and the outcome.

Typed values (:class:`Certificate` of one automaton, :class:`Bundle` of a family) travel between
the stages; ``to_dict``/``from_dict`` are used only where a certificate meets a file.

JSON (schema ``clare.certificate/1``): the automaton's content hash, the model's hash (of its
weight files), the encoder, and each method with its parameters, counts, result and counterexample;
:func:`summary` gives the same as a few readable lines. Files written by earlier versions of the
schema read back unchanged (``tests/verify/data/certificate_418aaef.json``).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clare.automata.automaton import Automaton
from clare.automata.canonical import content_hash
from clare.errors import SerializationError
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.sul import Start

SCHEMA = "clare.certificate/1"
BUNDLE_SCHEMA = SCHEMA + "+bundle"


def model_hash(model_dir: str | Path) -> str:
    """sha256 over the model's weight files (``*.safetensors`` in ``model_dir``, by name)."""
    root = Path(model_dir)
    files = sorted(p for p in root.glob("*.safetensors") if p.is_file())
    if not files:
        raise SerializationError(f"{root}: no .safetensors weights to hash")
    h = hashlib.sha256()
    for p in files:
        h.update(str(p.relative_to(root)).encode() + b"\0")
        h.update(p.read_bytes())
    return "sha256:" + h.hexdigest()


@dataclass(frozen=True)
class AutomatonRef:
    """The automaton a certificate is about: its name, content hash, state names and task."""

    name: str
    hash: str
    states: tuple[str, ...]
    task: str

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "hash": self.hash, "states": list(self.states),
                "task": self.task}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> AutomatonRef:
        return cls(d["name"], d["hash"], tuple(d.get("states", ())), d.get("task", ""))


@dataclass(frozen=True)
class StartRow:
    """One start's results (the initial state, or an NL-initialisation sentence): per method,
    True (passed) or the step of its counterexample."""

    start: Start | None
    passed: bool
    results: tuple[tuple[str, bool | int], ...]

    def to_dict(self) -> dict[str, Any]:
        return {"start": None if self.start is None else self.start.to_dict(),
                "passed": self.passed, **dict(self.results)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StartRow:
        s = d.get("start")
        return cls(None if s is None else Start(s["state"], s.get("sentence")),
                   bool(d["passed"]),
                   tuple((k, v) for k, v in d.items() if k not in ("start", "passed")))

    def where(self) -> str:
        return ("initial state" if self.start is None else
                f"{self.start.state!r} from {self.start.sentence!r}")


@dataclass(frozen=True)
class Certificate:
    """The certificate of one automaton's checks."""

    automaton: AutomatonRef
    model: str | None
    encoder: str | None
    passed: bool
    checks: tuple[Verdict, ...]
    starts: tuple[StartRow, ...]
    created: str
    clare_version: str
    extra: dict[str, Any] | None = None
    schema: str = SCHEMA

    @property
    def counterexamples(self) -> list[Counterexample]:
        return [v.counterexample for v in self.checks if v.counterexample is not None]

    @property
    def counterexample(self) -> Counterexample | None:
        """The earliest counterexample of all checks (None: every check passed)."""
        return min(self.counterexamples, key=lambda c: c.step, default=None)

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": self.schema,
            "created": self.created,
            "clare_version": self.clare_version,
            "automaton": self.automaton.to_dict(),
            "model": self.model,
            "encoder": self.encoder,
            "passed": self.passed,
            "checks": [v.to_dict() for v in self.checks],
            "starts": [r.to_dict() for r in self.starts],
            **({"extra": self.extra} if self.extra else {}),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Certificate:
        return cls(
            automaton=AutomatonRef.from_dict(d["automaton"]),
            model=d.get("model"), encoder=d.get("encoder"), passed=bool(d["passed"]),
            checks=tuple(Verdict.from_dict(c) for c in d["checks"]),
            starts=tuple(StartRow.from_dict(r) for r in d.get("starts", [])),
            created=d.get("created", ""), clare_version=d.get("clare_version", ""),
            extra=d.get("extra") or None, schema=d.get("schema", SCHEMA),
        )


@dataclass(frozen=True)
class Bundle:
    """Several automata's certificates (a family) under one document."""

    certificates: tuple[Certificate, ...]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.certificates)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": BUNDLE_SCHEMA, "passed": self.passed,
                "certificates": [c.to_dict() for c in self.certificates]}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Bundle:
        """A bundle document, or a single certificate's document as a bundle of one."""
        docs = d["certificates"] if "certificates" in d else [d]
        return cls(tuple(Certificate.from_dict(c) for c in docs))


def make(
    spec: Automaton,
    verdicts: Sequence[Verdict],
    model: str | None = None,
    encoder: str | None = None,
    task: str | None = None,
    extra: dict[str, Any] | None = None,
) -> Certificate:
    """The certificate of one automaton's checks."""
    from clare import __version__

    return Certificate(
        automaton=AutomatonRef(spec.name, content_hash(spec),
                               tuple(s.name for s in spec.states), task or spec.task),
        model=model, encoder=encoder, passed=all(v.passed for v in verdicts),
        checks=tuple(verdicts), starts=tuple(start_rows(verdicts)),
        created=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        clare_version=__version__, extra=extra or None,
    )


def certificate(
    spec: Automaton,
    verdicts: Sequence[Verdict],
    model: str | None = None,
    encoder: str | None = None,
    task: str | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """:func:`make`'s certificate as a JSON-ready dict."""
    return make(spec, verdicts, model, encoder, task, extra).to_dict()


def start_rows(verdicts: Sequence[Verdict]) -> list[StartRow]:
    """One row per start (initial state, each NL-initialisation sentence): every method's result
    there (True: passed; else the step of its counterexample)."""
    rows: dict[str, dict[str, Any]] = {}
    for v in verdicts:
        for r in v.counts.get("per_start", []):
            key = json.dumps(r["start"], sort_keys=True)
            row = rows.setdefault(key, {"start": r["start"], "passed": True})
            result = True if r.get("passed") else r.get("step", False)
            if row.get(v.method, True) is True:  # a method's second verdict keeps the first failure
                row[v.method] = result
            row["passed"] = row["passed"] and row[v.method] is True
    return [StartRow.from_dict(r) for r in rows.values()]


def per_start(verdicts: Sequence[Verdict]) -> list[dict[str, Any]]:
    """:func:`start_rows` as JSON-ready dicts."""
    return [r.to_dict() for r in start_rows(verdicts)]


def bundle(certificates: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Several automata's certificate dicts (a family) under one document."""
    return {"schema": BUNDLE_SCHEMA, "passed": all(c["passed"] for c in certificates),
            "certificates": list(certificates)}


def _typed(cert: Bundle | Certificate | dict[str, Any]) -> Bundle:
    if isinstance(cert, Bundle):
        return cert
    if isinstance(cert, Certificate):
        return Bundle((cert,))
    return Bundle.from_dict(cert)


def counterexamples(cert: Bundle | Certificate | dict[str, Any]) -> list[Counterexample]:
    return [x for c in _typed(cert).certificates for x in c.counterexamples]


def write(cert: Bundle | Certificate | dict[str, Any], path: str | Path) -> None:
    """Write atomically (temp file + rename): a crash never leaves half a certificate."""
    from clare.outputs import write_text

    doc = cert if isinstance(cert, dict) else cert.to_dict()
    write_text(path, json.dumps(doc, indent=2) + "\n", what="certificate")


def read(path: str | Path) -> dict[str, Any]:
    """A certificate file's JSON document (a bundle or one certificate)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SerializationError(f"{path}: cannot read certificate ({err})") from None
    if not isinstance(data, dict) or not str(data.get("schema", "")).startswith(SCHEMA):
        raise SerializationError(f"{path}: not a {SCHEMA} document")
    return data


def load(path: str | Path) -> Bundle:
    """A certificate file as a typed :class:`Bundle` (a single certificate: a bundle of one)."""
    data = read(path)
    try:
        return Bundle.from_dict(data)
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise SerializationError(f"{path}: malformed certificate ({err!r})") from None


def summary(cert: Bundle | Certificate | dict[str, Any]) -> str:
    """A few readable lines per automaton: each method, its statement or its counterexample."""
    lines: list[str] = []
    for c in _typed(cert).certificates:
        verdict = "PASSED" if c.passed else "FAILED"
        modes = ", ".join(f"{k} {(c.extra or {})[k]}" for k in ("starts", "stepping")
                          if (c.extra or {}).get(k))
        lines.append(f"{c.automaton.name or 'automaton'} ({c.automaton.hash[:19]}...): {verdict}"
                     + (f" ({modes})" if modes else ""))
        for check in c.checks:
            secs = check.counts.get("seconds")
            took = f" [{secs:.2f} s]" if isinstance(secs, int | float) else ""
            if check.counterexample is None:
                lines.append(f"  ok    {check.method}: {check.statement}{took}")
            else:
                lines.append(f"  FAIL  {check.method}: {check.counterexample.describe()}{took}")
        failed = [r for r in c.starts if not r.passed]
        if failed:
            lines.append(f"  {len(failed)} of {len(c.starts)} start(s) failed:")
            for r in failed:
                methods = ", ".join(f"{m} at step {v}" for m, v in r.results if v is not True)
                lines.append(f"    {r.where()}: {methods}")
    return "\n".join(lines)
