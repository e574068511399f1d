"""Counterexample-guided refinement: check the trained tracker the way ``clare verify`` does, add
the words it gets wrong to the training set, train on, repeat.

A round:

1. **check**: for every automaton, from every start the verifier uses (the initial state with
   h0 = 0, and each state's description as NL initialisation), draw ``words`` words from the
   verifier's own distribution (:class:`clare.verify.walks.WalkSampler`: least-used transition
   first, unread events fair coins, lengths up to ``max_length``), plus as many again with every
   step stretched into a run of the same event vector (geometric, mean ``run_mean``), and run
   them batched on the tracker and the DFA. The random stream is ``seed + 7919 * (round + 1)``,
   never the verifier's (its seed is the run's seed), so a certificate computed later is not
   run on the words trained on.
2. **add**: each failing word (at most ``max_words`` per automaton), cut a few steps after its
   first disagreement, plus ``copies - 1`` neighbours (the same alphabet-class sequence, hence the
   same DFA states, with fresh minterms and fresh unread events; runs kept as runs), labelled by
   the DFA, joins the training walks, starting as the failing word did (h0 = 0 or an
   NL-initialised h0). Their weight is their number (``copies`` per failing word); with
   ``weight`` > 0 that fraction of the batches is drawn from them alone instead.
3. **train** ``steps`` more steps (the held-out validation walks are untouched; model selection
   within the round is on them, as in the first fit). If the held-out walks' state or task
   accuracy ends lower than before the round, the round's starting weights are restored
   (recorded as ``reverted``) and the loop goes on with Adam's step lowered
   (:meth:`~clare.distill.train.Trainer.lower_step`), or stops once the training config's
   ``lr_drops`` are spent.

With ``snap_steps`` (the default, as ``clare verify`` checks: :mod:`clare.distill.stepping`)
the check is the closure check's: every state's canonical start (h0 = 0 or E(description)) and
each sentence start stepped once with every event vector, with snapped steps. A snapped tracker
is right on every word exactly when those are right, so the loop can stop when they are; a
failing one joins as a one-step walk from that start, the transition it got wrong.

The loop stops when a check finds nothing, after ``rounds`` rounds, or when the wall-clock budget
would be exceeded. Every round is recorded (:func:`refine`'s return value goes into the model's
metadata under ``refine``).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from clare.distill.dataset import Split
from clare.distill.stepping import STEP_MODE
from clare.distill.walks import Sampler, WalkBatch
from clare.errors import DistillError


@dataclass(frozen=True)
class RefineConfig:
    """How refinement runs (module docstring). ``rounds = 0`` turns it off."""

    rounds: int = 4
    words: int = 1000
    max_length: int = 32
    run_mean: float = 8.0
    steps: int = 200
    copies: int = 8
    max_words: int = 128
    tail: int = 4
    #: > 0: probability that a training batch is drawn from the refinement walks alone; 0 (the
    #: measured default): they join the training walks and are drawn like any other
    weight: float = 0.0
    #: the first fit before refinement stops after this many perfect evaluations (at most
    #: ``TrainConfig.patience``) and at this share of the budget: refinement does the rest
    fit_patience: int = 2
    fit_budget: float = 0.75
    #: dwell words per start (the robustness check's kind: read events held in runs of mean
    #: ``dwell_mean``, :mod:`.hold`), ``dwell_length`` steps each; 0: none
    dwell_words: int = 8
    dwell_length: int = 1024
    dwell_mean: float = 200.0
    #: a failing dwell word joins with this many copies (it is long), at most
    #: ``max_dwell_words`` per automaton
    dwell_copies: int = 2
    max_dwell_words: int = 8
    #: starts from this many *training* sentences per state beside the state's description
    #: (never a held-out one: those are the verifier's); from them a quarter of ``words``
    #: (the check's cost grows with its starts: 515 s for 4 per state and all the words, at a
    #: load average of 30 on 2 cores)
    sentence_starts: int = 1
    #: check as ``clare verify --stepping snap`` does (module docstring); False: the raw
    #: network's words (short, stretched and dwell words from every start)
    snap_steps: bool = STEP_MODE == "snap"

    def __post_init__(self) -> None:
        if self.rounds < 0 or self.words < 1 or self.steps < 1 or self.copies < 1:
            raise DistillError("refine: rounds >= 0, words, steps and copies >= 1 are needed")
        if not 0.0 <= self.weight <= 1.0:
            raise DistillError(f"refine: weight must be a probability, got {self.weight}")
        if self.max_length < 1 or self.run_mean < 1 or self.max_words < 1 or self.tail < 0:
            raise DistillError("refine: max_length, run_mean, max_words >= 1 and tail >= 0")
        if self.fit_patience < 1 or not 0.0 < self.fit_budget <= 1.0:
            raise DistillError("refine: fit_patience >= 1 and 0 < fit_budget <= 1")
        if (self.dwell_words < 0 or self.dwell_length < 1 or self.dwell_mean < 1
                or self.dwell_copies < 1 or self.max_dwell_words < 0 or self.sentence_starts < 0):
            raise DistillError("refine: dwell_words, max_dwell_words, sentence_starts >= 0; "
                               "dwell_length, dwell_mean, dwell_copies >= 1")

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def stretch(words: np.ndarray, lengths: np.ndarray, rng: np.random.Generator, mean: float,
            width: int) -> tuple[np.ndarray, np.ndarray]:
    """Every step of every word repeated a geometric number of times (mean ``mean``), cut at
    ``width`` steps: long runs of one event vector, as a robot's sensors give them."""
    out = np.zeros((len(words), width, words.shape[2]), dtype=bool)
    out_len = np.zeros(len(words), dtype=np.int64)
    for k in range(len(words)):
        reps = rng.geometric(1.0 / mean, size=int(lengths[k]))
        idx = np.repeat(np.arange(int(lengths[k])), reps)[:width]
        out[k, : len(idx)] = words[k, idx]
        out_len[k] = len(idx)
    return out, out_len


@dataclass(frozen=True, eq=False)
class Failure:
    """A word the tracker gets wrong: ``task`` (index in the family), ``start`` (a
    :class:`clare.verify.sul.Start`, or None: the initial state with h0 = 0), ``word`` (bool
    [T, n], cut ``tail`` steps after the disagreement) and ``first`` (the first disagreeing
    step)."""

    task: int
    start: Any
    word: np.ndarray
    first: int
    #: found by a dwell word (held events; refined with their own copies and cap)
    dwell: bool = False


def find_failures(tracker: Any, config: RefineConfig, rng: np.random.Generator,
                  automata: list | None = None,
                  sentences: dict[str, dict[str, list[str]]] | None = None,
                  ) -> list[Failure]:
    """Words the tracker gets wrong, per automaton and start (step 1 of the module docstring).

    The starts are the initial state, every state's description and, with ``sentences``
    (task -> state -> training sentences), ``config.sentence_starts`` of them per state drawn
    from ``rng``; from each, the short words, their stretched copies and ``config.dwell_words``
    dwell words. Returns one :class:`Failure` per wrong word."""
    from clare.verify.pair import Pair, nl_starts
    from clare.verify.sul import Start
    from clare.verify.tracker import TrackerSUL
    from clare.verify.walks import WalkSampler

    automata = automata if automata is not None else tracker.automata()
    if config.snap_steps:
        return snapped_failures(tracker, config, rng, automata, sentences)
    found = []
    for a in automata:
        j = list(tracker.tasks).index(a.name)
        pair = Pair(a, TrackerSUL(tracker, a))
        sampler = WalkSampler(pair)
        starts = nl_starts(a)
        pools = (sentences or {}).get(a.name, {})
        for s in a.states:
            pool = list(pools.get(s.name, ()))
            k = min(config.sentence_starts, len(pool))
            starts += [Start(s.name, pool[int(i)])
                       for i in rng.choice(len(pool), size=k, replace=False)] if k else []
        for start in starts:
            q0 = pair.spec_state(start)
            n = config.words if start is None or start.sentence is None else \
                max(1, config.words // 4)
            w1, l1 = sampler.sample(n, config.max_length, rng, q0)
            w2, l2 = sampler.sample(n, config.max_length, rng, q0)
            w2, l2 = stretch(w2, l2, rng, config.run_mean, config.max_length * 2)
            kinds = [(w1, l1, False), (w2, l2, False)]
            if config.dwell_words:
                w3, l3 = sampler.sample(config.dwell_words, config.dwell_length, rng, q0,
                                        min_length=config.dwell_length,
                                        run_mean=config.dwell_mean)
                kinds.append((w3, l3, True))
            for words, lengths, dwell in kinds:
                first, _, _ = pair.run(words, start, lengths)
                for k in np.flatnonzero(first >= 0):
                    end = min(int(lengths[k]), int(first[k]) + config.tail)
                    found.append(Failure(j, start, words[k, :end], int(first[k]), dwell))
    return found


def snapped_failures(tracker: Any, config: RefineConfig, rng: np.random.Generator,
                     automata: list, sentences: dict[str, dict[str, list[str]]] | None = None,
                     ) -> list[Failure]:
    """The closure check's one-step words (module docstring): from each state's canonical
    start and ``config.sentence_starts`` training sentences per state, every event vector
    once, with snapped steps. Returns one :class:`Failure` per wrong (start, vector)."""
    from clare.verify.closure import event_vectors
    from clare.verify.pair import Pair
    from clare.verify.sul import Start
    from clare.verify.tracker import TrackerSUL

    words = event_vectors(len(tracker.events))[:, None, :]
    found = []
    for a in automata:
        j = list(tracker.tasks).index(a.name)
        pair = Pair(a, TrackerSUL(tracker, a, step_snap=True))
        pools = (sentences or {}).get(a.name, {})
        starts: list[Start | None] = []
        for q, s in enumerate(a.states):
            starts.append(None if q == a.initial else Start(s.name, None))
            pool = list(pools.get(s.name, ()))
            k = min(config.sentence_starts, len(pool))
            starts += [Start(s.name, pool[int(i)])
                       for i in rng.choice(len(pool), size=k, replace=False)] if k else []
        for start in starts:
            first, _, _ = pair.run(words, start)
            for k in np.flatnonzero(first >= 0):
                found.append(Failure(j, start, words[k], int(first[k])))
    return found


def failure_walks(dataset: Any, failures: list[Failure], config: RefineConfig,
                  rng: np.random.Generator) -> Split:
    """The training walks made of ``failures`` and their neighbours (step 2), as a Split."""
    automata = dataset.automata
    samplers = {j: Sampler(automata[j], dataset.info.events) for j in range(len(automata))}
    per_task: dict[tuple[int, bool], int] = {}
    rows: list[tuple[int, int, bool, int, np.ndarray]] = []
    for f in failures:
        j, dwell = f.task, f.dwell
        if per_task.get((j, dwell), 0) >= (config.max_dwell_words if dwell else config.max_words):
            continue
        per_task[(j, dwell)] = per_task.get((j, dwell), 0) + 1
        s, a = samplers[j], automata[j]
        start = f.start
        q0 = a.initial if start is None else a.state_index(start.state)
        init = -1
        if start is not None:
            pool = dataset.state_train[j][q0]
            text = start.sentence or a.states[q0].description
            hit = [int(i) for i in pool if dataset.texts[int(i)] == text]
            init = hit[0] if hit else int(pool[0])
        word = np.asarray(f.word, dtype=bool)
        classes = [s.classify(v) for v in word]
        for c in range(config.dwell_copies if dwell else config.copies):
            if c == 0:
                w = word
            else:
                w = np.zeros_like(word)
                for i, cls in enumerate(classes):
                    same = i > 0 and np.array_equal(word[i], word[i - 1])
                    w[i] = w[i - 1] if same else s.vector(cls, rng, 0.0)
            rows.append((j, q0, start is not None, init, w))
    if not rows:
        raise DistillError("refine: no failing words to add")
    n, T, E = len(rows), max(len(r[4]) for r in rows), len(dataset.info.events)
    states = np.full((n, T + 1), -1, dtype=np.int32)
    events = np.zeros((n, T, E), dtype=bool)
    lengths = np.zeros(n, dtype=np.int32)
    for k, (j, q, _, _, w) in enumerate(rows):
        s = samplers[j]
        states[k, 0] = q
        for i, v in enumerate(w):
            q = int(s.table[q, s.classify(v)])
            states[k, i + 1] = q
        events[k, : len(w)] = w
        lengths[k] = len(w)
    task = np.array([r[0] for r in rows], dtype=np.int32)
    walks = WalkBatch(task, states, events, lengths, np.array([r[2] for r in rows], dtype=bool))
    task_text = np.array([int(dataset.task_train[j][0]) for j in task], dtype=np.int64)
    state_text = np.where(states >= 0, 0, -1).astype(np.int64)
    for k in range(n):
        pools = dataset.state_train[int(task[k])]
        for t in range(int(lengths[k]) + 1):
            state_text[k, t] = int(pools[int(states[k, t])][0])
    init_text = np.array([r[3] for r in rows], dtype=np.int64)
    return Split(walks, task_text, state_text, init_text)


def concat_splits(a: Split, b: Split) -> Split:
    """Two splits as one (padded to the longer walks)."""
    T1 = max(a.state_text.shape[1], b.state_text.shape[1])

    def pad(x: np.ndarray) -> np.ndarray:
        if x.shape[1] == T1:
            return x
        return np.concatenate([x, np.full((x.shape[0], T1 - x.shape[1]), -1, x.dtype)], axis=1)

    return Split(WalkBatch.concat([a.walks, b.walks]),
                 np.concatenate([a.task_text, b.task_text]),
                 np.concatenate([pad(a.state_text), pad(b.state_text)]),
                 np.concatenate([a.init_text, b.init_text]))


def _training_sentences(dataset: Any) -> dict[str, dict[str, list[str]]]:
    """task -> state -> its training sentences other than the description (the refinement's
    sentence starts; held-out sentences are never among them)."""
    out: dict[str, dict[str, list[str]]] = {}
    for j, a in enumerate(dataset.automata):
        out[a.name] = {s.name: [dataset.texts[int(i)] for i in dataset.state_train[j][q]
                                if dataset.texts[int(i)] != s.description]
                       for q, s in enumerate(a.states)}
    return out


def refine(
    trainer: Any,
    make_tracker: Callable[[Any], Any],
    config: RefineConfig,
    deadline: float | None,
    seed: int = 0,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Rounds of check / add / train on ``trainer`` until no failure, ``config.rounds`` rounds,
    or ``deadline`` (a ``time.perf_counter()`` value). ``make_tracker(net)`` builds a Tracker on
    a copy of the network. Returns the record stored in the model's metadata."""
    from clare import progress

    say = log or (lambda _m: None)
    record: dict[str, Any] = {"config": config.to_dict(), "seed": seed + 7919, "rounds": [],
                              "added_walks": 0}
    bar = progress.new(config.rounds + 1, "refine", unit="check")
    split = trainer.ds.splits["train"]
    last_round = 0.0
    for r in range(config.rounds + 1):
        t0 = time.perf_counter()
        rng = np.random.default_rng(seed + 7919 * (r + 1))
        tracker = make_tracker(copy.deepcopy(trainer.net))
        failures = find_failures(tracker, config, rng, sentences=_training_sentences(trainer.ds))
        checked = time.perf_counter() - t0
        by_task: dict[str, int] = {}
        for f in failures:
            name = trainer.ds.info.tasks[f.task]
            by_task[name] = by_task.get(name, 0) + 1
        entry: dict[str, Any] = {"round": r, "failing_words": len(failures), "by_task": by_task,
                                 "check_seconds": round(checked, 2)}
        if failures:
            f = min(failures, key=lambda x: x.first)
            entry["shortest"] = {"task": trainer.ds.info.tasks[f.task],
                                 "start": None if f.start is None else f.start.state,
                                 "first": f.first}
        record["rounds"].append(entry)
        say(f"refine round {r}: {len(failures)} failing words {by_task} ({checked:.1f}s check)")
        bar.set_postfix_str(f"{len(failures)} failing words")
        bar.update(1)
        if not failures or r == config.rounds:
            break
        estimate = checked + max(last_round, 0.0)
        if deadline is not None and time.perf_counter() + estimate > deadline:
            entry["stopped"] = "budget"
            break
        extra = failure_walks(trainer.ds, failures, config, rng)
        split = concat_splits(split, extra)
        if config.weight > 0:
            trainer.set_train(split, extra_from=len(trainer.ds.splits["train"]),
                              extra_weight=config.weight)
        else:
            trainer.set_train(split)
        record["added_walks"] += len(extra)
        t1 = time.perf_counter()
        trainer.net.eval()
        before = trainer.evaluate("val")
        saved = {k: v.detach().clone() for k, v in trainer.net.state_dict().items()}
        run = trainer.run
        budget = None if deadline is None else run.seconds + max(deadline - time.perf_counter(), 1)
        trainer.config = replace(trainer.config, max_steps=run.step + config.steps, budget=budget)
        run.stopped, run.perfect_streak, run.evals_since_best = "", 0, 0
        run.best_loss, trainer.best_state = float("inf"), None
        trainer.fit(None, progress=False)
        last_round = time.perf_counter() - t1
        entry.update({"added_walks": len(extra), "train_steps": config.steps,
                      "train_seconds": round(last_round, 2), "step": run.step})
        trainer.net.eval()
        after = trainer.evaluate("val")
        if (after["state_acc"], after["task_acc"]) < (before["state_acc"], before["task_acc"]):
            # never trade held-out walks for counterexamples: keep the round's starting weights
            trainer.net.load_state_dict(saved)
            trainer.best_state = saved
            entry["reverted"] = {"val_state_acc": after["state_acc"],
                                 "val_task_acc": after["task_acc"]}
            if run.lr_drops >= trainer.config.lr_drops:
                say(f"refine round {r}: held-out walks got worse ({after['state_acc']:.4%}); "
                    "reverted to the round's starting weights")
                break
            # the round's steps were too large: the next round goes on with smaller ones
            trainer.lower_step(entry["reverted"])
            say(f"refine round {r}: held-out walks got worse ({after['state_acc']:.4%}); "
                f"reverted, going on with the step lowered to {entry['reverted']['lr']:.2g}")
    bar.close()
    final = record["rounds"][-1]
    record["passed"] = final["failing_words"] == 0
    return record
