"""Extraction: learn a Moore machine from the system with L* and compare it with the spec exactly.

Angluin's L* (1987, through AALpy) with the system under test as the system under learning: inputs
are the spec's alphabet classes (stepped with their representative vectors), the output of a word
is the decoded state after it. Equivalence queries are answered exactly against the spec DFA by a
breadth-first search of the product hypothesis x spec (as Weiss, Goldberg & Yahav 2018 do with an
abstraction of the network): a shortest word on which they differ is run on the system itself. If
the system agrees with the spec there, the hypothesis was wrong and the word goes back to L*; if
not, it is a real counterexample and learning stops.

No product counterexample means the learned machine equals the spec -- but L* has only seen the
words it queried. So the system is then tested against it (= the spec) with the W-method
(Vasilevskii 1973, Chow 1978): every access word of a state followed by every word of length
<= m + 1 (the outputs name the states, so the characterising set is {empty word}), run with the
batched prefix-sharing engine. Passing it proves the system equivalent to the spec *if* it behaves
as a Moore machine with at most n + m states; a failure is a real counterexample, which also goes
back to L* so that the extracted machine shows the fault.

A drifting network is no such machine: it agrees on every short word and parts from the spec
after a long dwell, so no W-method suite of practical depth refutes its hypothesis. The
conformance test therefore goes on with statistical words (:mod:`clare.verify.walks`: geometric
lengths of mean 48, half in runs) from every state's access word, ``conformance_words`` per
state. Every counterexample is shrunk (:func:`clare.verify.shrink.shrink`).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from clare.automata.automaton import Automaton, Edge, State
from clare.automata.equivalence import product_search
from clare.automata.guards import TRUE, AllOf, AnyOf, Guard, Has, NotHas
from clare.automata.table import Table
from clare.verify import settings
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.pair import Pair
from clare.verify.shrink import shrink
from clare.verify.sul import Start


@dataclass(frozen=True)
class ExtractedMachine:
    """The learned machine as an :class:`Automaton` (states named by their decoded output) and
    the verdict (its counterexample is a real one, confirmed on the system)."""

    automaton: Automaton
    verdict: Verdict
    outputs: tuple[str, ...] = ()  # the decoded output of each extracted state

    def difference(self, spec: Automaton) -> list[frozenset[str]] | None:
        """A shortest word (over spec's class representatives) on which the extracted machine's
        outputs and the spec's states differ, or None: an exact check of the result."""
        mine, reps = self.automaton, spec.alphabet.representatives
        delta = [[mine.step(p, rep) for rep in reps] for p in range(mine.num_states)]
        word = _moore_difference(delta, mine.initial, list(self.outputs), spec, spec.initial)
        return None if word is None else [reps[c] for c in word]


def _aalpy_classes():
    from aalpy.base import SUL, Oracle

    class SystemSUL(SUL):
        """The system under test, one word at a time, as AALpy's SUL (outputs: label names)."""

        def __init__(self, pair: Pair, start: Start | None) -> None:
            super().__init__()
            self.pair, self.start = pair, start
            self.h: Any = None

        def pre(self) -> None:
            self.h = self.pair.sut.initial(1, self.start)

        def post(self) -> None:
            self.h = None

        def step(self, letter: int | None) -> str:
            if letter is not None:
                self.h = self.pair.sut.step(self.h, self.pair.class_vectors[[letter]])
            return self.pair.label(int(self.pair.sut.output(self.h)[0]))

    class SpecOracle(Oracle):
        """Exact equivalence against the spec by product BFS; candidates confirmed on the system."""

        def __init__(self, alphabet: list[int], sul: SUL, pair: Pair, start: Start | None,
                     extra_states: int, conformance_words: int, seed: int):
            super().__init__(alphabet, sul)
            self.pair, self.start, self.extra_states = pair, start, extra_states
            self.walks_per_state, self.seed = conformance_words, seed
            self.real: Counterexample | None = None
            self.walk_words = 0
            self.rounds = 0
            self.refuted = 0
            self.conformance_words = 0

        def conformance_words_left(self) -> bool:
            return self.walks_per_state > 0 and self.walk_words == 0

        def find_cex(self, hypothesis):
            self.rounds += 1
            word = product_difference(hypothesis, self.pair, self.start)
            if word is None:
                if self.real is not None:
                    return None
                cex, n = conformance(self.pair, self.start, self.extra_states)
                self.conformance_words += n["words"]
                if cex is None and self.conformance_words_left():
                    cex, n = walk_conformance(self.pair, self.start, self.walks_per_state,
                                              self.seed)
                    self.walk_words += n["words"]
                if cex is None:
                    return None
                self.real = shrink(self.pair, cex)
                vectors = self.pair.vectors(cex.word)[:, self.pair.spec_cols]
                classes = self.pair.spec.classify(vectors)
                return tuple(int(c) for c in classes)
            cex = self.pair.counterexample(
                self.pair.class_vectors[np.asarray(word, dtype=np.int64)], len(word),
                self.start, "extract",
            )
            if cex is not None:
                self.real = self.real or shrink(self.pair, cex)
                return None
            self.refuted += 1
            return tuple(word)

    return SystemSUL, SpecOracle


def conformance(
    pair: Pair, start: Start | None, extra_states: int
) -> tuple[Counterexample | None, dict[str, int]]:
    """The W-method suite of the spec for ``extra_states`` (module docstring), batched."""
    from clare.verify.exhaustive import search_from
    from clare.verify.sul import concat

    access = access_words(pair, start)
    states = sorted(access, key=lambda q: (len(access[q]), q))
    roots = [access[q] for q in states]
    hs = []
    for word in roots:
        h = pair.sut.initial(1, start)
        for c in word:
            h = pair.sut.step(h, pair.class_vectors[[c]])
        hs.append(h)
    q = np.asarray(states, dtype=np.int64)
    return search_from(pair, concat(pair.sut, hs), q, roots, extra_states + 1, start, "extract")


def access_words(pair: Pair, start: Start | None) -> dict[int, np.ndarray]:
    """A shortest class word to every reachable spec state from ``start`` (breadth-first)."""
    table = np.asarray(pair.spec.table)
    q0 = pair.spec_state(start)
    access = {q0: np.zeros(0, dtype=np.int64)}
    queue = deque([q0])
    while queue:
        q = queue.popleft()
        for c in range(pair.num_classes):
            t = int(table[q, c])
            if t not in access:
                access[t] = np.append(access[q], c)
                queue.append(t)
    return access


def walk_conformance(
    pair: Pair, start: Start | None, words_per_state: int, seed: int = settings.SEED
) -> tuple[Counterexample | None, dict[str, int]]:
    """``words_per_state`` statistical words (the default P of :mod:`clare.verify.statistical`)
    after every state's access word, batched; the first confirmed divergence, or None."""
    from clare.verify.walks import WalkSampler

    sampler = WalkSampler(pair)
    rng = np.random.default_rng(seed)
    parts, lengths = [], []
    for q, acc in sorted(access_words(pair, start).items()):
        words, n = sampler.sample_mixed(words_per_state, rng, q, settings.MEAN_LENGTH,
                                        settings.MAX_LENGTH, settings.RUN_FRACTION,
                                        settings.RUN_MEAN)
        prefix = np.repeat(pair.class_vectors[acc][None], len(words), axis=0)
        parts.append(np.concatenate([prefix, words], axis=1))
        lengths.append(n + len(acc))
    width = max(w.shape[1] for w in parts)
    full = np.zeros((sum(len(w) for w in parts), width, len(pair.events)), dtype=bool)
    row = 0
    for w in parts:
        full[row : row + len(w), : w.shape[1]] = w
        row += len(w)
    all_lengths = np.concatenate(lengths)
    first, _, _ = pair.run(full, start, all_lengths)
    cex, _ = pair.first_confirmed(full, first, start, "extract")
    return cex, {"words": len(full), "steps": int(all_lengths.sum())}


def product_difference(hypothesis: Any, pair: Pair, start: Start | None) -> list[int] | None:
    """A shortest class word on which an AALpy Moore machine and the spec output different labels
    (breadth-first over the reachable product), or None when they are equivalent."""
    states = hypothesis.states
    index = {id(s): i for i, s in enumerate(states)}
    delta = [[index[id(s.transitions[c])] for c in range(pair.num_classes)] for s in states]
    return _moore_difference(delta, index[id(hypothesis.initial_state)],
                             [s.output for s in states], pair.spec, pair.spec_state(start))


def _moore_difference(delta: list[list[int]], initial: int, outputs: list[str], spec: Automaton,
                      spec_start: int) -> list[int] | None:
    """A shortest class word after which a Moore machine over the spec's classes (``delta``,
    ``initial``, output names) and the spec (from ``spec_start``, outputs its state names)
    output differently, or None: the product search of :mod:`clare.automata.equivalence`."""
    ids: dict[str, int] = {}
    mine = np.array([ids.setdefault(o, len(ids)) for o in outputs], dtype=np.int64)
    theirs = np.array([ids.setdefault(s.name, len(ids)) for s in spec.states], dtype=np.int64)
    ta = Table(np.array(delta, dtype=np.int64).reshape(len(outputs), -1), initial, mine)
    tb = Table(np.asarray(spec.table), spec_start, theirs)
    return product_search(ta, tb, lambda p, q: mine[p] != theirs[q])


def extract(
    pair: Pair,
    start: Start | None = None,
    max_rounds: int = 50,
    name: str = "",
    extra_states: int = settings.EXTRA_STATES,
    conformance_words: int = settings.CONFORMANCE_WORDS,
    seed: int = settings.SEED,
) -> ExtractedMachine:
    """Run L* on the system (module docstring).

    - ``pair``: the spec and the system; ``start``: where every query starts (``None``: the
      initial state; a :class:`~clare.verify.sul.Start`: NL initialisation);
    - ``max_rounds``: a :class:`VerificationError` when L* has not converged by then;
    - ``extra_states``: the W-method's m; ``conformance_words``: statistical words after every
      state's access word (0: W-method only); ``seed``: their random stream;
    - ``name``: the extracted automaton's name (default ``SPEC_extracted``)."""
    from aalpy.learning_algs import run_Lstar

    system_sul, spec_oracle = _aalpy_classes()
    t0 = time.perf_counter()
    alphabet = list(range(pair.num_classes))
    sul = system_sul(pair, start)
    oracle = spec_oracle(alphabet, sul, pair, start, extra_states, conformance_words, seed)
    hypothesis, info = run_Lstar(
        alphabet, sul, oracle, automaton_type="moore", max_learning_rounds=max_rounds,
        return_data=True, print_level=0,
    )
    automaton, outputs = to_automaton(hypothesis, pair, name or f"{pair.spec.name}_extracted")
    cex = oracle.real
    if cex is None and product_difference(hypothesis, pair, start) is not None:  # max_rounds
        # stopped by max_rounds with a hypothesis still unlike the spec: not a verdict of agreement
        from clare.errors import VerificationError

        raise VerificationError(f"L* did not converge in {max_rounds} rounds")
    verdict = Verdict(
        method="extract",
        parameters={"algorithm": "L* (Angluin 1987, AALpy), Moore outputs = decoded state",
                    "conformance": f"W-method, {extra_states} extra state(s), then "
                    f"{conformance_words} statistical words after every state's access word",
                    "extra_states": extra_states, "conformance_words": conformance_words,
                    "start": None if start is None else start.to_dict(), "max_rounds": max_rounds},
        counts={
            "rounds": oracle.rounds,
            "membership_queries": int(info.get("queries_learning", 0)),
            "steps": int(info.get("steps_learning", 0)),
            "refuted_hypotheses": oracle.refuted,
            "conformance_words": oracle.conformance_words,
            "conformance_walks": oracle.walk_words,
            "extracted_states": automaton.num_states,
            "seconds": round(time.perf_counter() - t0, 3),
        },
        counterexample=cex,
        statement=(
            f"the Moore machine learned from the tracker ({automaton.num_states} states) is "
            "equivalent to the spec (exact product check), and the tracker passes the W-method "
            f"suite for up to {extra_states} extra state(s) and {conformance_words} statistical "
            "words from every state"
        ),
        extra={"extracted_states": [s.name for s in automaton.states]},
    )
    return ExtractedMachine(automaton, verdict, outputs)


def check(pair: Pair, start: Start | None = None, max_rounds: int = 50,
          extra_states: int = settings.EXTRA_STATES,
          conformance_words: int = settings.CONFORMANCE_WORDS) -> Verdict:
    """:func:`extract`'s verdict alone."""
    return extract(pair, start, max_rounds, extra_states=extra_states,
                   conformance_words=conformance_words).verdict


def counterexample(pair: Pair, start: Start | None = None) -> Counterexample | None:
    """:func:`extract`'s counterexample alone (None: it passed)."""
    return check(pair, start).counterexample


def to_automaton(hypothesis: Any, pair: Pair, name: str) -> tuple[Automaton, tuple[str, ...]]:
    """An AALpy Moore machine over class indices -> a clare :class:`Automaton` over the spec's
    events, guards spelt as the minterms of each class group (drawable with ``clare show``),
    and each state's output."""
    states = list(hypothesis.states)
    states.sort(key=lambda s: (s is not hypothesis.initial_state, str(s.state_id)))
    index = {id(s): i for i, s in enumerate(states)}
    counts: dict[str, int] = {}
    for s in states:
        counts[s.output] = counts.get(s.output, 0) + 1
    seen: dict[str, int] = {}
    accepting = {s.name for s in pair.spec.states if s.accepting}
    descriptions = {s.name: s.description for s in pair.spec.states}
    out_states = []
    for s in states:
        k = seen.get(s.output, 0)
        seen[s.output] = k + 1
        label = s.output if counts[s.output] == 1 else f"{s.output}_{k}"
        out_states.append(State(
            label, descriptions.get(s.output, f"decodes {s.output}"), s.output in accepting,
        ))
    edges = []
    for s in states:
        groups: dict[int, list[int]] = {}
        for c in range(pair.num_classes):
            groups.setdefault(index[id(s.transitions[c])], []).append(c)
        edges.append(tuple(Edge(class_guard(pair.spec, cs), t) for t, cs in groups.items()))
    automaton = Automaton(
        events=pair.spec.events, states=tuple(out_states), initial=0, edges=tuple(edges),
        task=pair.spec.task, name=name,
    )
    return automaton, tuple(s.output for s in states)


def class_guard(spec: Automaton, classes: list[int]) -> Guard:
    """A guard true exactly on the minterms of ``classes`` (over ``spec.alphabet.read``), as a
    small sum of products (Quine-McCluskey prime implicants, covered greedily)."""
    alphabet = spec.alphabet
    if len(classes) == alphabet.size:
        return TRUE
    class_of = np.asarray(alphabet.class_of)
    on = [int(m) for m in np.flatnonzero(np.isin(class_of, classes))]
    n = len(alphabet.read)
    terms: list[Guard] = []
    for care, value in _cover(on, n):
        lits = tuple(
            Has(e) if (value >> i) & 1 else NotHas(e)
            for i, e in enumerate(alphabet.read) if (care >> i) & 1
        )
        terms.append(lits[0] if len(lits) == 1 else AllOf(lits))
    return terms[0] if len(terms) == 1 else AnyOf(tuple(terms))


def _cover(on: list[int], n: int) -> list[tuple[int, int]]:
    """Implicants (care mask, value) covering exactly the minterms ``on`` of n variables."""
    full = (1 << n) - 1
    level = {(full, m) for m in on}
    primes: set[tuple[int, int]] = set()
    while level:
        merged, used = set(), set()
        for care, value in level:
            for i in range(n):
                bit = 1 << i
                if care & bit and (care, value ^ bit) in level:
                    merged.add((care & ~bit, value & ~bit))
                    used.update({(care, value), (care, value ^ bit)})
        primes |= level - used
        level = merged
    left, chosen = set(on), []
    covers = {p: {m for m in on if (m & p[0]) == p[1]} for p in primes}
    while left:
        best = max(sorted(covers), key=lambda p: (len(covers[p] & left), -bin(p[0]).count("1")))
        chosen.append(best)
        left -= covers[best]
    return chosen


#: the name this class had before it was renamed, so that one name means one thing
#: (``clare.dsl.Extraction`` is the task code extracted from an LLM's answer); kept only so that
#: code written against it still imports, to be removed once nothing does
Extraction = ExtractedMachine
