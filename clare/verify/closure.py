"""Closure: a complete check of a system whose every step snaps to one of finitely many hidden
states (:mod:`clare.distill.stepping`: the tracker run with ``step_snap``).

Such a system is a finite machine over its *canonical* hidden states. The check walks that
machine breadth-first from every start: each state reached (a start's own hidden state, then
every canonical state a step lands on) is stepped with **every** event vector (all 2^n over the
system's events), and each successor must decode as the spec's successor and be a canonical
state. Nothing is sampled, so when it passes the system equals the spec on every word of every
length from the checked starts, by induction on the word: the word's hidden state after k steps
is a state the check reached, whose successors it compared. (The batched step differs from a
robot's batch-of-one step only in floating-point rounding; a counterexample is confirmed on the
system's own one-robot path, as every checker's is.)

The bounded exhaustive check (Biere et al. 1999) proves the same for words up to its depth over
one representative per alphabet class; closure needs no depth, and checks every vector of
every class, unread events included.

A system offers it with two methods: ``canonical_states() -> (names, H)`` (the states a step
snaps to, as one batch) and ``canonical_index(H) -> int array`` (each row's index in it, -1 for
a row that is none of them).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence

import numpy as np

from clare.errors import LimitExceeded, VerificationError
from clare.verify import settings
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.pair import Pair
from clare.verify.sul import Start, concat


def snaps(sut: object) -> bool:
    """Whether ``sut`` offers its canonical states and steps to them."""
    return hasattr(sut, "canonical_states") and bool(getattr(sut, "step_snap", True))


def applies(pair: Pair, max_events: int = settings.CLOSURE_MAX_EVENTS) -> bool:
    """Whether closure can run on ``pair``: the system snaps its steps, and 2^n is small."""
    return snaps(pair.sut) and len(pair.events) <= max_events


def event_vectors(n: int) -> np.ndarray:
    """All 2^n event vectors, bool ``[2^n, n]``, in binary order."""
    return np.array(list(itertools.product((False, True), repeat=n)), dtype=bool).reshape(-1, n)


def check(
    pair: Pair,
    starts: Sequence[Start | None] | None = None,
    max_events: int = settings.CLOSURE_MAX_EVENTS,
) -> Verdict:
    """Closure from every start (default ``pair.starts()``), each searched on its own
    (``counts["per_start"]``: passed, or the step of its shortest counterexample); the verdict's
    counterexample is the shortest of all, confirmed on the system."""
    sut = pair.sut
    if not snaps(sut):
        raise VerificationError(
            "closure needs a system whose steps snap to canonical states",
            hint="verify a tracker with --stepping snap")
    n = len(pair.events)
    if n > max_events:
        raise LimitExceeded(f"closure steps every state with all 2^{n} event vectors; at most "
                            f"2^{max_events} are allowed", hint="raise max_events")
    starts = pair.starts() if starts is None else list(starts)
    vectors = event_vectors(n)
    names, _ = sut.canonical_states()
    t0 = time.perf_counter()
    best: Counterexample | None = None
    totals = {"steps": 0, "unconfirmed": 0, "depth": 0}
    reached: set[int] = set()
    per_start = []
    for s in starts:
        cex, seen, counts = search(pair, s, vectors)
        reached |= seen
        for k in ("steps", "unconfirmed"):
            totals[k] += counts[k]
        totals["depth"] = max(totals["depth"], counts["depth"])
        per_start.append({"start": None if s is None else s.to_dict(), "passed": cex is None,
                          "step": None if cex is None else cex.step})
        if cex is not None and (best is None or cex.step < best.step):
            best = cex
    counts = {
        "starts": len(starts),
        "vectors": len(vectors),
        "canonical": len(names),
        "reached": sorted(names[j] for j in reached),
        **totals,
        "per_start": per_start,
        "seconds": round(time.perf_counter() - t0, 3),
    }
    return Verdict(
        method="closure",
        parameters={"events": n, "vectors": len(vectors),
                    "starts": [None if s is None else s.to_dict() for s in starts]},
        counts=counts,
        counterexample=best,
        statement=(
            f"every hidden state a snapped step reaches from {len(starts)} start(s) is one of "
            f"{len(names)} canonical states, and each, stepped with all {len(vectors)} event "
            "vectors, decodes as the spec's successor: the tracker follows the spec on every "
            "word of every length from these starts"
        ),
    )


def search(pair: Pair, start: Start | None, vectors: np.ndarray
           ) -> tuple[Counterexample | None, set[int], dict[str, int]]:
    """Breadth-first from one start: a shortest confirmed counterexample (or None), the
    canonical states reached, and counts (steps, unconfirmed candidates, depth)."""
    sut = pair.sut
    n = len(pair.events)
    counts = {"steps": 0, "unconfirmed": 0, "depth": 0}
    h = sut.initial(1, start)
    q = pair.spec_state(start)
    reached: set[int] = set()
    if int(sut.output(h)[0]) != int(pair.label_map[q]):
        cex, u = _confirm(pair, np.zeros((0, n), dtype=bool), start)
        counts["unconfirmed"] += u
        if cex is not None:
            return cex, reached, counts
    # (hidden state [1, d], spec state, access word [k, n]) per node of the search
    frontier = [(h, q, np.zeros((0, n), dtype=bool))]
    while frontier:
        nxt = []
        for h, q, word in frontier:
            h1 = sut.step(concat(sut, [h] * len(vectors)), vectors)
            q1 = pair.spec_sul.step(np.full(len(vectors), q, dtype=np.int64), vectors)
            counts["steps"] += len(vectors)
            wrong = sut.output(h1) != pair.label_map[q1]
            index = np.asarray(sut.canonical_index(h1), dtype=np.int64)
            if ((index < 0) & ~wrong).any():
                raise VerificationError(
                    "a snapped step left the canonical states with a right output: the "
                    "system does not snap as it says, and closure proves nothing about it")
            for v in np.flatnonzero(wrong):
                cex, u = _confirm(pair, np.concatenate([word, vectors[v][None]]), start)
                counts["unconfirmed"] += u
                if cex is not None:
                    return cex, reached, counts
            for v in np.flatnonzero(~wrong):
                j = int(index[v])
                if j not in reached:
                    reached.add(j)
                    nxt.append((sut.take(h1, np.asarray([v])), int(q1[v]),
                                np.concatenate([word, vectors[v][None]])))
        frontier = nxt
        counts["depth"] += 1
    return None, reached, counts


def _confirm(pair: Pair, word: np.ndarray, start: Start | None
             ) -> tuple[Counterexample | None, int]:
    cex = pair.counterexample(word, len(word), start, "closure")
    return cex, int(cex is None)
