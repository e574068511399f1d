"""Paraphrase sets for tasks and sub-tasks, with train and held-out lists kept apart.

Training sentences of an automaton come from its task file (``TASK``/``TASK_PARAPHRASES``, each
state's description and ``STATE_PARAPHRASES``) plus the ``train`` lists of an optional TOML file;
held-out sentences come only from the TOML file's ``heldout`` lists and are never trained on::

    [task]
    train = ["Grab the banner and bring it home.", ...]
    heldout = ["Units, secure the marker and haul it back to the command post.", ...]

    [states.explore]
    train = [...]
    heldout = [...]

By convention the file for ``examples/tasks/flag_return.clare`` is
``examples/paraphrases/flag_return.toml`` (see :func:`find_file`).
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from clare.automata.automaton import Automaton
from clare.distill.sentences import Sentence
from clare.errors import DistillError


@dataclass(frozen=True)
class ParaphraseSet:
    """The sentences of one automaton: ``task_*`` for the whole task, ``states_*`` per state
    name. Train lists are never empty (they start with the canonical description)."""

    task_train: tuple[str, ...]
    task_heldout: tuple[str, ...]
    states_train: dict[str, tuple[str, ...]]
    states_heldout: dict[str, tuple[str, ...]]
    source: str | None = None

    def counts(self) -> dict[str, int]:
        return {
            "task_train": len(self.task_train),
            "task_heldout": len(self.task_heldout),
            "state_train": sum(len(v) for v in self.states_train.values()),
            "state_heldout": sum(len(v) for v in self.states_heldout.values()),
        }


def find_file(task_path: str | Path, directory: str | Path | None = None) -> Path | None:
    """The paraphrase file of a task file: ``DIRECTORY/<stem>.toml`` when ``directory`` is given,
    else ``<task dir>/../paraphrases/<stem>.toml`` or ``<task dir>/<stem>.paraphrases.toml``."""
    task_path = Path(task_path)
    stem = task_path.stem
    if directory is not None:
        cands = [Path(directory) / f"{stem}.toml"]
    else:
        cands = [task_path.parent.parent / "paraphrases" / f"{stem}.toml",
                 task_path.parent / f"{stem}.paraphrases.toml"]
    return next((c for c in cands if c.is_file()), None)


def _dedupe(items: list[str]) -> tuple[str, ...]:
    return tuple(dict.fromkeys(s.strip() for s in items if s and s.strip()))


def _strings(value: object, where: str) -> list[str]:
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
        raise DistillError(f"{where}: expected a list of strings")
    return list(value)


def load(a: Automaton, path: str | Path | None = None) -> ParaphraseSet:
    """The paraphrase set of ``a``: its own sentences plus those of the TOML file at ``path``."""
    extra: dict = {}
    if path is not None:
        path = Path(path)
        try:
            extra = tomllib.loads(path.read_text(encoding="utf-8"))
        except OSError as err:
            raise DistillError(f"{path}: cannot read paraphrase file: {err}") from None
        except tomllib.TOMLDecodeError as err:
            raise DistillError(f"{path}: not valid TOML: {err}") from None
        unknown = set(extra) - {"task", "states"}
        if unknown:
            raise DistillError(f"{path}: unknown sections {sorted(unknown)}",
                               hint="use [task] and [states.<name>]")
    where = str(path) if path is not None else (a.name or "automaton")
    task_sec = extra.get("task", {}) or {}
    states_sec = extra.get("states", {}) or {}
    names = {s.name for s in a.states}
    unknown_states = set(states_sec) - names
    if unknown_states:
        raise DistillError(
            f"{where}: paraphrases for unknown states {sorted(unknown_states)}",
            hint=f"the automaton's states are {sorted(names)}",
        )
    task_train = _dedupe([a.task, *a.task_paraphrases,
                          *_strings(task_sec.get("train"), f"{where} [task] train")])
    task_heldout = _dedupe(_strings(task_sec.get("heldout"), f"{where} [task] heldout"))
    states_train: dict[str, tuple[str, ...]] = {}
    states_heldout: dict[str, tuple[str, ...]] = {}
    for s in a.states:
        sec = states_sec.get(s.name, {}) or {}
        states_train[s.name] = _dedupe([
            s.description or s.name.replace("_", " "), *s.paraphrases,
            *_strings(sec.get("train"), f"{where} [states.{s.name}] train"),
        ])
        states_heldout[s.name] = _dedupe(
            _strings(sec.get("heldout"), f"{where} [states.{s.name}] heldout"))
    if not task_train[0]:
        task_train = (a.name or "task",) + task_train[1:]
    _check_disjoint(where, "task", task_train, task_heldout)
    for name in states_train:
        _check_disjoint(where, f"states.{name}", states_train[name], states_heldout[name])
    return ParaphraseSet(task_train, task_heldout, states_train, states_heldout,
                         str(path) if path is not None else None)


def _check_disjoint(where: str, section: str, train: tuple[str, ...],
                    heldout: tuple[str, ...]) -> None:
    both = set(s.lower() for s in train) & set(s.lower() for s in heldout)
    if both:
        raise DistillError(
            f"{where} [{section}]: held-out sentences also used for training: {sorted(both)[:3]}",
            hint="a held-out sentence must not appear in the task file or the train list",
        )


def from_sentences(a: Automaton, sentences: Sequence[Sentence], heldout: bool = True,
                   keep_own: bool = True) -> ParaphraseSet:
    """The paraphrase set of ``a`` from the sentence engine's records (:mod:`.sentences`):
    ``train`` records of its task and states are trained on (after the task file's own sentences
    when ``keep_own``, else after the canonical ones only), ``heldout`` records (when
    ``heldout``) are the held-out lists. Records of other tasks are ignored."""
    name = a.name or "task"
    mine = [s for s in sentences if s.task == name]
    states = {s.name for s in a.states}
    unknown = sorted({s.state for s in mine if s.state is not None and s.state not in states})
    if unknown:
        raise DistillError(f"sentences for unknown states {unknown} of task {name!r}",
                           hint=f"its states are {sorted(states)}")

    def pick(state: str | None, split: str) -> list[str]:
        return [s.text for s in mine if s.state == state and s.split == split]

    own_task = [a.task, *a.task_paraphrases] if keep_own else [a.task]
    task_train = _dedupe([*own_task, *pick(None, "train")]) or (name,)
    task_held = _dedupe(pick(None, "heldout")) if heldout else ()
    st_train: dict[str, tuple[str, ...]] = {}
    st_held: dict[str, tuple[str, ...]] = {}
    for s in a.states:
        own = [s.description or s.name.replace("_", " ")]
        if keep_own:
            own += list(s.paraphrases)
        st_train[s.name] = _dedupe([*own, *pick(s.name, "train")])
        st_held[s.name] = _dedupe(pick(s.name, "heldout")) if heldout else ()
    train_keys = {x.lower() for x in task_train}
    task_held = tuple(x for x in task_held if x.lower() not in train_keys)
    for k in st_held:
        keys = {x.lower() for x in st_train[k]}
        st_held[k] = tuple(x for x in st_held[k] if x.lower() not in keys)
    return ParaphraseSet(task_train, task_held, st_train, st_held, "sentences")
