"""Certificates: what was checked, of which model against which automaton, and the outcome.

JSON (schema ``clare.certificate/1``): the automaton's content hash, the model's hash (of its
weight files), the encoder, and each method with its parameters, counts, result and counterexample;
:func:`summary` gives the same as a few readable lines.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clare.automata.automaton import Automaton
from clare.automata.canonical import content_hash
from clare.errors import SerializationError
from clare.verify.counterexample import Counterexample, Verdict

SCHEMA = "clare.certificate/1"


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


def certificate(
    spec: Automaton,
    verdicts: Sequence[Verdict],
    model: str | None = None,
    encoder: str | None = None,
    task: str | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The certificate of one automaton's checks as a JSON-ready dict."""
    from clare import __version__

    return {
        "schema": SCHEMA,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "clare_version": __version__,
        "automaton": {"name": spec.name, "hash": content_hash(spec),
                      "states": [s.name for s in spec.states], "task": task or spec.task},
        "model": model,
        "encoder": encoder,
        "passed": all(v.passed for v in verdicts),
        "checks": [v.to_dict() for v in verdicts],
        "starts": per_start(verdicts),
        **({"extra": extra} if extra else {}),
    }


def per_start(verdicts: Sequence[Verdict]) -> list[dict[str, Any]]:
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
    return list(rows.values())


def bundle(certificates: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Several automata's certificates (a family) under one document."""
    return {"schema": SCHEMA + "+bundle", "passed": all(c["passed"] for c in certificates),
            "certificates": list(certificates)}


def counterexamples(cert: dict[str, Any]) -> list[Counterexample]:
    docs = cert.get("certificates", [cert])
    return [Counterexample.from_dict(c["counterexample"])
            for d in docs for c in d["checks"] if c.get("counterexample")]


def write(cert: dict[str, Any], path: str | Path) -> None:
    """Write atomically (temp file + rename): a crash never leaves half a certificate."""
    from clare.outputs import write_text

    write_text(path, json.dumps(cert, indent=2) + "\n", what="certificate")


def read(path: str | Path) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise SerializationError(f"{path}: cannot read certificate ({err})") from None
    if not str(data.get("schema", "")).startswith(SCHEMA):
        raise SerializationError(f"{path}: not a {SCHEMA} document")
    return data


def summary(cert: dict[str, Any]) -> str:
    """A few readable lines per automaton: each method, its statement or its counterexample."""
    lines: list[str] = []
    for c in cert.get("certificates", [cert]):
        a = c["automaton"]
        verdict = "PASSED" if c["passed"] else "FAILED"
        lines.append(f"{a['name'] or 'automaton'} ({a['hash'][:19]}...): {verdict}")
        for check in c["checks"]:
            secs = check["counts"].get("seconds")
            took = f" [{secs:.2f} s]" if isinstance(secs, int | float) else ""
            if check["passed"]:
                lines.append(f"  ok    {check['method']}: {check['statement']}{took}")
            else:
                cex = Counterexample.from_dict(check["counterexample"])
                lines.append(f"  FAIL  {check['method']}: {cex.describe()}{took}")
        failed = [r for r in c.get("starts", []) if not r["passed"]]
        if failed:
            lines.append(f"  {len(failed)} of {len(c['starts'])} start(s) failed:")
            for r in failed:
                where = ("initial state" if r["start"] is None else
                         f"{r['start']['state']!r} from {r['start']['sentence']!r}")
                methods = ", ".join(f"{m} at step {r[m]}" for m in r
                                    if m not in ("start", "passed") and r[m] is not True)
                lines.append(f"    {where}: {methods}")
    return "\n".join(lines)
