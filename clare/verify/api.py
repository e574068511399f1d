"""The one entry point: ``clare.verify.check(model, automaton, **settings) -> Report``.

``model`` is anything :func:`clare.verify.adapt.pair_for` accepts: a model with the low-level
API of :mod:`clare.verify.model` (``initial_hidden(batch)``, ``step_hidden(h, events)``,
``decode(h)``; sentence input only when it declares ``takes_sentences = True``), a
:func:`clare.verify.model.wrap`-ed cell and decoder, a distilled ``Tracker``, a
:class:`~clare.verify.sul.BatchedSUL`, or a :class:`~clare.verify.pair.Pair`. ``automaton`` is an
:class:`~clare.automata.Automaton` or the path of a task file (``.clare``) or of IR JSON.
``settings`` are the fields of :class:`~clare.verify.settings.SuiteConfig`, whose defaults are the
default suite every entry point runs.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clare.automata.automaton import Automaton
from clare.errors import UsageError
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.settings import DEFAULTS, SuiteConfig


@dataclass(frozen=True)
class Report:
    """The verdicts of one suite run on one automaton. Iterating gives the verdicts."""

    automaton: Automaton
    verdicts: tuple[Verdict, ...]
    config: SuiteConfig

    @property
    def passed(self) -> bool:
        return all(v.passed for v in self.verdicts)

    @property
    def counterexamples(self) -> list[Counterexample]:
        """Every check's counterexample, in the order the checks ran."""
        return [v.counterexample for v in self.verdicts if v.counterexample is not None]

    @property
    def counterexample(self) -> Counterexample | None:
        """The shortest counterexample of all checks (None: everything passed)."""
        return min(self.counterexamples, key=lambda c: (c.step, len(c.word)), default=None)

    def __iter__(self) -> Iterator[Verdict]:
        return iter(self.verdicts)

    def __len__(self) -> int:
        return len(self.verdicts)

    def __getitem__(self, i: int) -> Verdict:
        return self.verdicts[i]

    def certificate(self, model: str | None = None, encoder: str | None = None) -> dict:
        """The ``clare.certificate/1`` document of this run."""
        from clare.verify import certificate

        return certificate.certificate(self.automaton, self.verdicts, model=model,
                                       encoder=encoder)

    def summary(self) -> str:
        from clare.verify import certificate

        return certificate.summary(self.certificate())


def load_automaton(automaton: Automaton | str | Path) -> Automaton:
    """An automaton as given, or read from a task file (``.clare``) or IR JSON (``.json``)."""
    if isinstance(automaton, Automaton):
        return automaton
    path = Path(automaton)
    if not path.is_file():
        raise UsageError(f"{path}: no such task file")
    if path.suffix == ".json":
        from clare.automata.io_json import load

        return load(path)
    from clare.dsl import load_task

    return load_task(path)


def check(model: Any, automaton: Automaton | str | Path, *,
          sentences: dict[str, list[str]] | None = None, **settings: Any) -> Report:
    """Run the default suite (changed by ``settings``) on ``model`` against ``automaton``;
    ``sentences`` (state -> sentences) add NL-initialisation starts for a model that takes
    sentences. Returns a :class:`Report`; raises nothing on a counterexample."""
    from clare.verify.adapt import pair_for
    from clare.verify.suite import run

    config = DEFAULTS.updated(**settings)
    spec = load_automaton(automaton)
    pair = pair_for(model, spec)
    return Report(spec, tuple(run(pair, config, sentences)), config)
