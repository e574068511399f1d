"""Verify a distilled model directory: every automaton of its family, one certificate bundle."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from clare.distill.starts import START_MODE
from clare.distill.stepping import STEP_MODE
from clare.errors import UsageError
from clare.verify import certificate
from clare.verify.extract import ExtractedMachine
from clare.verify.pair import Pair
from clare.verify.suite import SuiteConfig, methods, run
from clare.verify.tracker import TrackerSUL

if TYPE_CHECKING:
    from clare.distill.tracker import Tracker


def verify_tracker(
    tracker: Tracker,
    model_dir: str | Path | None,
    config: SuiteConfig,
    sentences: dict[str, list[str]] | None = None,
    tasks: Sequence[str] | None = None,
    sentences_by_task: dict[str, dict[str, list[str]]] | None = None,
    model: str | None = None,
    progress: bool | None = None,
    starts: str = START_MODE,
    stepping: str = STEP_MODE,
) -> tuple[certificate.Bundle, dict[str, ExtractedMachine]]:
    """Run the suite on each automaton of ``tracker``'s family (or only ``tasks``); returns the
    certificate bundle and the extracted machines by automaton name. ``sentences`` (state ->
    sentences, every automaton) or ``sentences_by_task`` (automaton name -> that) are the
    NL-initialisation starts of every check, with a result per sentence in the certificate.
    ``model``: the model's hash when the caller has it (else hashed from ``model_dir``).
    ``starts``: ``"snap"`` or ``"raw"``, how a sentence start runs (:mod:`clare.distill.starts`;
    recorded in each certificate); ``stepping``: ``"snap"`` or ``"raw"``, how every step runs
    (:mod:`clare.distill.stepping`; recorded too; with snap the suite adds the closure check).
    A progress bar (:mod:`clare.progress`) counts the checks."""
    from clare import progress as progress_mod

    automata = tracker.automata()
    if tasks:
        unknown = sorted(set(tasks) - {a.name for a in automata})
        if unknown:
            raise UsageError(f"no task named {unknown} in this model",
                             hint=f"its tasks are {[a.name for a in automata]}")
        automata = [a for a in automata if a.name in set(tasks)]
    if model is None and model_dir is not None:
        model = certificate.model_hash(model_dir)
    encoder = tracker.meta.get("encoder", {}).get("id")
    certs, extracted = [], {}
    with progress_mod.bar(len(automata) * len(methods(config)), "verify", unit="check",
                          show=progress) as bar:
        for a in automata:
            pair = Pair(a, TrackerSUL(tracker, a, snap=starts == "snap",
                                         step_snap=stepping == "snap"))
            found: list[ExtractedMachine] = []
            given = sentences if sentences_by_task is None else sentences_by_task.get(a.name)

            def done(method: str, name: str = a.name) -> None:
                bar.set_postfix_str(f"{name}: {method} done")
                bar.update(1)

            verdicts = run(pair, config, given, found, on_check=done)
            if found:
                extracted[a.name] = found[0]
            certs.append(certificate.make(
                a, verdicts, model=model, encoder=encoder, task=a.task,
                extra={"model_dir": None if model_dir is None else str(model_dir),
                       "starts": starts, "stepping": stepping},
            ))
    return certificate.Bundle(tuple(certs)), extracted
