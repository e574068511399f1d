"""Shrinking: a counterexample cut down to a locally minimal word, as Hypothesis shrinks.

A counterexample is shrunk by passes of smaller candidate words, all run batched on both systems;
a candidate is kept when it still fails, ordered by (first divergence, true events) so a kept
candidate is strictly smaller. The passes (MacIver & Donaldson 2020 describe the same moves as
Hypothesis' "shrink passes" over a choice sequence; here the choices are the steps of the word):

1. **cut** at the first divergence (every counterexample already ends there);
2. **drop steps**: chunks of len/2, len/4, ..., 1 consecutive steps (delta debugging, Zeller &
   Hildebrandt 2002), so a 10^4-step word loses most of its steps in a few rounds;
3. **shorten dwells**: a run of one repeated event vector cut to half, a quarter, one step;
4. **drop events**: one true event at a time (unread events first: the failure rarely needs them);
5. **canonical steps**: a step replaced by its alphabet class' representative vector.

After each round that finds smaller failing candidates, the best one is confirmed on the system
(:meth:`Pair.counterexample`, re-run alone) and, when several single-step or single-event
deletions all fail, their union is tried too. It stops when no candidate fails (the word is then
*locally minimal*: no single step or event can be dropped; a round or time budget can stop it
earlier on a word of thousands of steps), then an exhaustive search up to the
word's length replaces it with a shortest one when that search is cheap.
"""

from __future__ import annotations

import numpy as np

from clare.verify.counterexample import Counterexample
from clare.verify.pair import Pair

#: Largest prefix tree searched exhaustively for a shorter counterexample after the passes.
EXHAUSTIVE_WORDS = 200_000
#: Most steps (candidates x length) one shrink round runs.
ROUND_STEPS = 1_000_000
#: Most rounds.
MAX_ROUNDS = 400
#: Wall-clock budget of one shrink (seconds): past it the smallest word so far is kept.
SECONDS = 60.0
#: Failing candidates of a round re-run alone before the round gives up (a batched run and a
#: lone run of a network can round differently near a decision boundary).
CONFIRM_TRIES = 3


def _size(word: np.ndarray) -> tuple[int, int]:
    return len(word), int(word.sum())


def candidates(pair: Pair, word: np.ndarray, budget: int = ROUND_STEPS) -> list[np.ndarray]:
    """The smaller words of one round (module docstring, passes 2-5), cheapest-to-try first,
    at most ``budget`` steps in all."""
    n = len(word)
    out: list[np.ndarray] = []
    used = 0

    def add(w: np.ndarray) -> bool:
        nonlocal used
        if used + len(w) > budget:
            return False
        out.append(w)
        used += len(w)
        return True

    k = n // 2
    while k >= 1:  # drop chunks
        for i in range(0, n, k):
            if not add(np.concatenate([word[:i], word[i + k:]])):
                return out
        k //= 2
    for i, j in _runs(word):  # shorten dwells
        r = j - i
        for keep in sorted({r // 2, r // 4, 1} - {0, r}):
            if not add(np.concatenate([word[: i + keep], word[j:]])):
                return out
    read = np.zeros(word.shape[1], dtype=bool)
    read[pair.spec_cols] = True
    on = np.argwhere(word)
    on = on[np.lexsort((on[:, 0], read[on[:, 1]]))]  # unread events first
    for i, e in on:  # drop events
        w = word.copy()
        w[i, e] = False
        if not add(w):
            return out
    if n:
        rep = pair.class_vectors[pair.spec.classify(word[:, pair.spec_cols])]
        for i in np.flatnonzero((rep != word).any(axis=1)):  # canonical steps
            w = word.copy()
            w[i] = rep[i]
            if not add(w):
                return out
    return out


def _runs(word: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [i, j) of one repeated event vector (length >= 2), longest first."""
    runs, i = [], 0
    while i < len(word):
        j = i + 1
        while j < len(word) and np.array_equal(word[j], word[i]):
            j += 1
        if j - i >= 2:
            runs.append((i, j))
        i = j
    return sorted(runs, key=lambda r: r[0] - r[1])


def _run_batch(pair: Pair, cands: list[np.ndarray], cex: Counterexample) -> np.ndarray:
    width = max((len(w) for w in cands), default=0)
    padded = np.zeros((len(cands), width, len(pair.events)), dtype=bool)
    lengths = np.zeros(len(cands), dtype=np.int64)
    for j, w in enumerate(cands):
        padded[j, : len(w)] = w
        lengths[j] = len(w)
    first, _, _ = pair.run(padded, cex.start, lengths)
    return first


def shrink(pair: Pair, cex: Counterexample, max_rounds: int = MAX_ROUNDS,
           seconds: float = SECONDS) -> Counterexample:
    """A locally minimal confirmed counterexample from the same start (module docstring);
    within ``max_rounds`` rounds and ``seconds`` of wall-clock time, else the smallest so far."""
    import time

    best = cex
    t0 = time.perf_counter()
    for _ in range(max_rounds):
        if time.perf_counter() - t0 > seconds:
            break
        word = pair.vectors(best.word)
        if len(word) == 0:
            break
        cands = candidates(pair, word)
        if not cands:
            break
        first = _run_batch(pair, cands, best)
        failing = [j for j in np.flatnonzero(first >= 0)]
        smaller = [
            (int(first[j]), int(cands[j][: first[j]].sum()), j) for j in failing
            if (int(first[j]), int(cands[j][: first[j]].sum())) < _size(word)
        ]
        if not smaller:
            break
        found = None
        for f, _, j in sorted(smaller)[:CONFIRM_TRIES]:
            found = pair.counterexample(cands[j], f, best.start, cex.method)
            if found is not None:
                break
        if found is None:
            break
        union = _union(pair, word, cands, [j for _, _, j in smaller], best)
        if union is not None and _size(pair.vectors(union.word)) < _size(
                pair.vectors(found.word)):
            found = union
        best = found
    if exhaustive_cheap(pair, best.step):
        from clare.verify.exhaustive import search

        shorter, _ = search(pair, best.step, best.start, method=cex.method)
        if shorter is not None and (shorter.step, sum(map(len, shorter.word))) <= (
                best.step, sum(map(len, best.word))):
            best = shorter
    return best


def exhaustive_cheap(pair: Pair, length: int) -> bool:
    from clare.verify.exhaustive import num_words

    return num_words(pair.num_classes, length) <= EXHAUSTIVE_WORDS


def _union(pair: Pair, word: np.ndarray, cands: list[np.ndarray], failing: list[int],
           best: Counterexample) -> Counterexample | None:
    """All failing single-event deletions applied at once (when the word kept its length)."""
    same = [j for j in failing if len(cands[j]) == len(word)]
    if len(same) < 2:
        return None
    w = word.copy()
    for j in same:
        w &= cands[j]
    first = _run_batch(pair, [w], best)
    if first[0] < 0:
        return None
    return pair.counterexample(w, int(first[0]), best.start, best.method)


def is_locally_minimal(pair: Pair, cex: Counterexample) -> bool:
    """No single step and no single true event of the word can be dropped with the word still
    failing (from the same start): the property :func:`shrink` guarantees."""
    word = pair.vectors(cex.word)
    cands = [np.delete(word, i, axis=0) for i in range(len(word))]
    for i, e in np.argwhere(word):
        w = word.copy()
        w[i, e] = False
        cands.append(w)
    if not cands:
        return True
    return not (_run_batch(pair, cands, cex) >= 0).any()
