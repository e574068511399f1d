"""Verify a distilled model directory: every automaton of its family, one certificate bundle."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clare.errors import UsageError
from clare.verify import certificate
from clare.verify.extract import ExtractedMachine
from clare.verify.pair import Pair
from clare.verify.suite import SuiteConfig, run
from clare.verify.tracker import TrackerSUL


def verify_tracker(
    tracker: Any,
    model_dir: str | Path | None,
    config: SuiteConfig,
    sentences: dict[str, list[str]] | None = None,
    tasks: Sequence[str] | None = None,
    sentences_by_task: dict[str, dict[str, list[str]]] | None = None,
) -> tuple[dict[str, Any], dict[str, ExtractedMachine]]:
    """Run the suite on each automaton of ``tracker``'s family (or only ``tasks``); returns the
    certificate bundle and the extracted machines by automaton name. ``sentences`` (state ->
    sentences, every automaton) or ``sentences_by_task`` (automaton name -> that) are the
    NL-initialisation starts of every check, with a result per sentence in the certificate."""
    automata = tracker.automata()
    if tasks:
        unknown = sorted(set(tasks) - {a.name for a in automata})
        if unknown:
            raise UsageError(f"no task named {unknown} in this model",
                             hint=f"its tasks are {[a.name for a in automata]}")
        automata = [a for a in automata if a.name in set(tasks)]
    model = certificate.model_hash(model_dir) if model_dir is not None else None
    encoder = tracker.meta.get("encoder", {}).get("id")
    certs, extracted = [], {}
    for a in automata:
        pair = Pair(a, TrackerSUL(tracker, a))
        found: list[ExtractedMachine] = []
        given = sentences if sentences_by_task is None else sentences_by_task.get(a.name)
        verdicts = run(pair, config, given, found)
        if found:
            extracted[a.name] = found[0]
        certs.append(certificate.certificate(
            a, verdicts, model=model, encoder=encoder, task=a.task,
            extra={"model_dir": None if model_dir is None else str(model_dir)},
        ))
    return certificate.bundle(certs), extracted
