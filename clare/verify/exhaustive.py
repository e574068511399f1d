"""Exhaustive bounded check: every word up to depth D over the spec's alphabet classes.

Breadth-first over the prefix tree, with the hidden states of a whole level batched: level d holds
the C^d prefixes of length d in lexicographic order (C alphabet classes, each stepped with its
representative vector), and level d + 1 is made by repeating every row C times and stepping each
copy on one class. Every prefix is stepped once, so a depth-D check costs C + C^2 + ... + C^D steps
instead of the D * C^D of checking the words one by one, and the first level with a disagreement
yields a shortest counterexample (lexicographically least among the shortest). Run from the initial
state and from each state reached by natural-language initialisation.

Bounded model checking in the sense of Biere et al. (1999), with the network as the system.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from clare.errors import LimitExceeded
from clare.verify import settings
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.pair import Pair
from clare.verify.shrink import shrink
from clare.verify.sul import Start

#: Default most words (prefix-tree nodes) one exhaustive check may visit.
MAX_WORDS = 20_000_000


def num_words(classes: int, depth: int) -> int:
    """Prefix-tree nodes of depth 0..depth: 1 + C + ... + C^depth."""
    return sum(classes**d for d in range(depth + 1))


def search(
    pair: Pair, depth: int, start: Start | None = None, method: str = "exhaustive"
) -> tuple[Counterexample | None, dict[str, int]]:
    """BFS from one start; returns a confirmed shortest counterexample (or None) and counts."""
    h = pair.sut.initial(1, start)
    q = np.full(1, pair.spec_state(start), dtype=np.int64)
    return search_from(pair, h, q, [np.zeros(0, dtype=np.int64)], depth, start, method)


def search_from(
    pair: Pair,
    h: object,
    q: np.ndarray,
    roots: list[np.ndarray],
    depth: int,
    start: Start | None = None,
    method: str = "exhaustive",
) -> tuple[Counterexample | None, dict[str, int]]:
    """BFS to ``depth`` below a batch of roots: ``h`` and ``q`` are the system's hidden states
    and the spec's states after the class words ``roots`` (read from ``start``). Every node is
    compared; the first level with a confirmed disagreement gives the counterexample (node order:
    root, then the suffix in lexicographic order)."""
    c = pair.num_classes
    table = np.asarray(pair.spec.table, dtype=np.int64)
    steps = unconfirmed = 0
    words = 0
    for d in range(depth + 1):
        if d > 0:
            parent = np.repeat(np.arange(len(q)), c)
            cls = np.tile(np.arange(c), len(q))
            h = pair.sut.step(pair.sut.take(h, parent), pair.class_vectors[cls])
            q = table[q[parent], cls]
            steps += len(cls)
        words += len(q)
        bad = np.flatnonzero(pair.label_map[q] != pair.sut.output(h))
        # shortest first: a root's own length counts
        bad = sorted(bad.tolist(), key=lambda i: (len(roots[i // c**d]), i))
        for i in bad:
            classes = np.concatenate([roots[i // c**d], _digits(i % c**d, c, d)])
            cex = pair.counterexample(pair.class_vectors[classes], len(classes), start, method)
            if cex is not None:
                return cex, {"words": words, "steps": steps, "unconfirmed": unconfirmed}
            unconfirmed += 1
    return None, {"words": words, "steps": steps, "unconfirmed": unconfirmed}


def _digits(i: int, base: int, length: int) -> np.ndarray:
    out = np.zeros(length, dtype=np.int64)
    for k in range(length - 1, -1, -1):
        i, out[k] = divmod(i, base)
    return out


def check(
    pair: Pair,
    depth: int = settings.DEPTH,
    starts: Sequence[Start | None] | None = None,
    max_words: int = MAX_WORDS,
) -> Verdict:
    """Every class word up to ``depth`` from every start.

    - ``pair``: the spec and the system (:class:`~clare.verify.pair.Pair`);
    - ``depth``: the longest word (0: only the decoded start);
    - ``starts``: ``None`` in the list is the initial state, a :class:`~clare.verify.sul.Start`
      NL initialisation; default ``pair.starts()`` (the initial state and every state's
      description, or the initial state alone for a system without sentence input);
    - ``max_words``: a :class:`LimitExceeded` instead of a check visiting more prefix-tree nodes.

    Every start is searched (``counts["per_start"]``: the length of each one's shortest
    counterexample); the verdict's counterexample is the shortest of all."""
    starts = pair.starts() if starts is None else list(starts)
    total = num_words(pair.num_classes, depth) * len(starts)
    if total > max_words:
        raise LimitExceeded(
            f"an exhaustive check to depth {depth} over {pair.num_classes} classes from "
            f"{len(starts)} starts visits {total} words (limit {max_words})",
            hint="lower --depth, or rely on the statistical check for longer words",
        )
    t0 = time.perf_counter()
    best: Counterexample | None = None
    counts: dict = {"words": 0, "steps": 0, "unconfirmed": 0, "starts": len(starts)}
    results = []
    for start in starts:
        cex, n = search(pair, depth, start)
        for k in ("words", "steps", "unconfirmed"):
            counts[k] += n[k]
        results.append({"start": None if start is None else start.to_dict(),
                        "passed": cex is None, "step": None if cex is None else cex.step})
        if cex is not None and (best is None or cex.step < best.step):
            best = cex
    if best is not None:  # shortest already; drop the events it does not need
        best = shrink(pair, best)
    counts["per_start"] = results
    counts["seconds"] = round(time.perf_counter() - t0, 3)
    return Verdict(
        method="exhaustive",
        parameters={"depth": depth, "classes": pair.num_classes,
                    "starts": [None if s is None else s.to_dict() for s in starts]},
        counts=counts,
        counterexample=best,
        statement=(
            f"every word of length <= {depth} over the {pair.num_classes} alphabet classes, from "
            f"{len(starts)} start(s), is decoded as the spec's state at every step"
        ),
    )


def counterexample(pair: Pair, depth: int, start: Start | None = None) -> Counterexample | None:
    """A shortest confirmed counterexample of length <= ``depth`` from ``start``, or None."""
    return search(pair, depth, start)[0]
