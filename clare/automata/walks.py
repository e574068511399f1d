"""Least-used-transition walks on a DFA: one rule for verification, distillation and Hypothesis.

The rule (the coverage bias of thesis 4.1.3 / Table 4.1, made to cover *transitions*): in spec
state q the next transition q -> q' is drawn uniformly among the successors q' of q that this
walk has taken least often so far (so every transition out of a state is taken early, however
few event vectors trigger it); then an alphabet class leading to q' uniformly; then a minterm of
that class uniformly (the values of the events the automaton reads).

Here, once: the tables a walk draws from (:class:`TransitionTables`), the tie-break
(:func:`least_used`) and the step in two forms that consume randomness differently, so that
each caller keeps its random stream (the same seed gives the same training walks and the same
verification words as before the three copies were merged):

- :func:`least_used_step`: one walk, one step, choices delegated to the caller (a numpy
  Generator in :mod:`clare.distill.walks`' *spread* walks, Hypothesis draws in
  :func:`clare.automata.strategies.walks`);
- :class:`LeastUsedWalks`: ``n`` words at once, vectorised (the stated distribution P of the
  statistical and robustness checks, :mod:`clare.verify.walks`), which also counts a transition
  that leaves its strongly connected component as used once from the start, so a walk stays in
  a component until it has covered it.

P of :class:`LeastUsedWalks`, for one word from state q0 (draws independent across words):

1. the length is uniform on ``min_length .. max_length``, or, with ``mean_length``, geometric:
   ``min_length - 1 + G`` with G geometric of mean ``mean_length - min_length + 1``, cut at
   ``max_length`` (a long tail well past the training length);
2. the next transition by the rule above (exits of a component count as used once);
3. an alphabet class leading there uniformly, then a minterm of that class uniformly;
4. every event of ``events`` that the automaton does not read is true with probability
   ``noise`` (a tracker must ignore them);
5. with ``run_mean`` > 1, the word comes in *runs*: after each fresh draw (2-3) the same read
   events repeat for a geometric number of steps of mean ``run_mean`` (the automaton follows
   them wherever they lead), with the unread events redrawn at every step -- a robot's sensors
   report one situation for many steps, and a tracker must hold its state through the dwell.

numpy only (no torch): walks are over the DFA.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from clare.automata.automaton import Automaton

#: the tie-break noise: counts are integers, so adding U[0, 0.5) and taking the argmin picks
#: uniformly among the least-used entries and never a more-used one
TIE_BREAK = 0.5


def least_used(used: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Index (along the last axis) of a least-used entry of ``used``, uniform among ties;
    ``inf`` marks entries that cannot be chosen. Draws ``rng.random(used.shape)``."""
    return np.argmin(used + rng.random(used.shape) * TIE_BREAK, axis=-1)


class TransitionTables:
    """What a least-used walk draws from, for one automaton (built once, read-only).

    - ``table[q, c]``: successor of q on class c; ``class_of[m]``: class of minterm m;
    - ``targets[q]``: the distinct successors of q, sorted; ``to[q][t]``: the classes taking q
      to t; ``minterms[c]``: the minterms of class c (all as int arrays);
    - dense, padded copies for vectorised draws: ``successor[q, t]``, ``classes[q, t, :]``
      (-1 padding) with ``num_classes_to[q, t]``, ``minterm_table[c, :]`` (0 padding) with
      ``num_minterms[c]``; ``exits[q, t]``: 1.0 where q -> t leaves q's strongly connected
      component, else 0.0 (float: the walks' starting counts).

    numpy's default integer (int64) is the dtype of every integer table.
    """

    def __init__(self, automaton: Automaton) -> None:
        table = np.asarray(automaton.table)
        nq, nc = table.shape
        self.table = table
        class_of = np.asarray(automaton.alphabet.class_of)
        self.class_of = class_of.astype(np.int64)
        self.minterms = [np.flatnonzero(class_of == c) for c in range(nc)]
        self.targets = [sorted({int(t) for t in table[q]}) for q in range(nq)]
        self.to = [{t: np.flatnonzero(table[q] == t) for t in self.targets[q]}
                   for q in range(nq)]
        per = [[np.flatnonzero(table[q] == t) for t in range(nq)] for q in range(nq)]
        width = max(len(c) for row in per for c in row)
        self.classes = np.full((nq, nq, width), -1)
        self.num_classes_to = np.zeros((nq, nq), dtype=np.int64)
        for q in range(nq):
            for t in range(nq):
                self.classes[q, t, : len(per[q][t])] = per[q][t]
                self.num_classes_to[q, t] = len(per[q][t])
        self.successor = self.num_classes_to > 0
        reach = self.successor | np.eye(nq, dtype=bool)  # reach[q, t]: t reachable from q
        while not (reach == (closer := reach | (reach @ reach))).all():  # squaring: log2(nq)
            reach = closer
        self.exits = np.where(self.successor & ~(reach & reach.T), 1.0, 0.0)
        mwidth = max(len(m) for m in self.minterms)
        self.minterm_table = np.zeros((nc, mwidth), np.int64)
        self.num_minterms = np.asarray([len(m) for m in self.minterms])
        for c, m in enumerate(self.minterms):
            self.minterm_table[c, : len(m)] = m


def least_used_step(
    tables: TransitionTables,
    q: int,
    used: dict[tuple[int, int], int],
    pick_least: Callable[[np.ndarray], int],
    pick: Callable[[np.ndarray], int],
) -> tuple[int, int]:
    """One step of one walk in state ``q`` by the rule (module docstring): returns (target,
    class) and counts the transition in ``used`` ((q, target) -> times taken by this walk).

    ``pick_least(counts)`` chooses an index among the least of ``counts`` (the uses of
    ``tables.targets[q]``, in that order), ``pick(options)`` one of ``options`` uniformly: the
    caller's source of randomness."""
    targets = tables.targets[q]
    counts = np.array([used.get((q, t), 0) for t in targets])
    target = targets[int(pick_least(counts))]
    used[(q, target)] = used.get((q, target), 0) + 1
    return target, int(pick(tables.to[q][target]))


def rng_choosers(
    rng: np.random.Generator,
) -> tuple[Callable[[np.ndarray], int], Callable[[np.ndarray], int]]:
    """``(pick_least, pick)`` for :func:`least_used_step` from a numpy Generator."""
    return (lambda counts: int(least_used(counts, rng)), lambda options: int(rng.choice(options)))


def minterm_bits(m: np.ndarray | int, n_read: int) -> np.ndarray:
    """The read events' values (bool, last axis in ``alphabet.read`` order) of minterm(s) m."""
    return ((np.asarray(m)[..., None] >> np.arange(n_read)) & 1).astype(bool)


class LeastUsedWalks:
    """Draws words from P (module docstring) over the event order ``events`` (a superset of
    the automaton's; the events it does not read are noise)."""

    def __init__(self, automaton: Automaton, events: Sequence[str], noise: float = 0.5) -> None:
        self.tables = TransitionTables(automaton)
        self.events = tuple(events)
        self.noise = noise
        index = {e: i for i, e in enumerate(self.events)}
        read = automaton.alphabet.read
        self.read_cols = np.asarray([index[e] for e in read], dtype=np.int64)
        self.unread_cols = np.asarray(
            [i for i, e in enumerate(self.events) if e not in set(read)], dtype=np.int64
        )

    def sample(
        self,
        n: int,
        max_length: int,
        rng: np.random.Generator,
        start_state: int,
        min_length: int = 1,
        mean_length: float | None = None,
        run_mean: float = 1.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` words from P: a (n, T, events) bool array and the lengths (n,). T is
        ``max_length`` for uniform lengths, the longest drawn word for geometric ones."""
        tb = self.tables
        lengths = self.lengths(n, max_length, rng, min_length, mean_length)
        width = max_length if mean_length is None else int(lengths.max(initial=0))
        words = np.zeros((n, width, len(self.events)), dtype=bool)
        counts = np.repeat(tb.exits[None], n, axis=0)  # float, like the tie-break noise
        q = np.full(n, start_state)
        rows = np.arange(n)
        m = np.zeros(n, dtype=np.int64)
        left = np.zeros(n)  # steps the current run still repeats (whole numbers)
        for i in range(width):
            used = counts[rows, q]  # a copy (fancy indexing)
            used[~tb.successor[q]] = np.inf
            target = least_used(used, rng)
            k = tb.num_classes_to[q, target]
            cls = tb.classes[q, target, (rng.random(n) * k).astype(np.int64)]
            fresh = tb.minterm_table[cls, (rng.random(n) * tb.num_minterms[cls]).astype(np.int64)]
            repeat = left > 0
            m = np.where(repeat, m, fresh)
            target = np.where(repeat, tb.table[q, tb.class_of[m]], target)
            counts[rows, q, target] += 1
            if run_mean > 1:
                left = np.where(repeat, left - 1, rng.geometric(1.0 / run_mean, size=n) - 1)
            words[:, i, self.read_cols] = minterm_bits(m, len(self.read_cols))
            # (no unread events: an empty draw, which leaves the random stream where it was)
            words[:, i, self.unread_cols] = rng.random((n, len(self.unread_cols))) < self.noise
            q = target
        words &= (np.arange(width)[None, :] < lengths[:, None])[:, :, None]  # past the end: 0
        return words, lengths

    def sample_mixed(
        self,
        n: int,
        rng: np.random.Generator,
        start_state: int,
        mean_length: float,
        max_length: int,
        run_fraction: float,
        run_mean: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` words: ``round(n * run_fraction)`` of them in runs (mean ``run_mean``), the
        others not, all of geometric length (mean ``mean_length``, cut at ``max_length``)."""
        k = int(round(n * run_fraction)) if run_mean > 1 else 0
        parts = [self.sample(n - k, max_length, rng, start_state, mean_length=mean_length)]
        if k:
            parts.append(self.sample(k, max_length, rng, start_state, mean_length=mean_length,
                                     run_mean=run_mean))
        width = max(w.shape[1] for w, _ in parts)
        words = np.concatenate([np.pad(w, ((0, 0), (0, width - w.shape[1]), (0, 0)))
                                for w, _ in parts])
        return words, np.concatenate([ln for _, ln in parts])

    @staticmethod
    def lengths(n: int, max_length: int, rng: np.random.Generator, min_length: int = 1,
                mean_length: float | None = None) -> np.ndarray:
        """Step 1 of P: ``n`` word lengths."""
        if mean_length is None:
            return rng.integers(min_length, max_length + 1, size=n)
        p = 1.0 / max(1.0, mean_length - min_length + 1)
        return np.minimum(min_length - 1 + rng.geometric(p, size=n), max_length)

    def describe(self, max_length: int, min_length: int = 1, mean_length: float | None = None,
                 run_mean: float = 1.0) -> str:
        """P in words, for certificates."""
        length = (f"length uniform on {min_length}..{max_length}" if mean_length is None else
                  f"length geometric with mean {mean_length:g} (at least {min_length}, cut at "
                  f"{max_length})")
        runs = (f", read events repeated in runs of geometric length, mean {run_mean:g}"
                if run_mean > 1 else "")
        return (
            f"coverage-biased walks (least-used transition first), {length}, class and minterm "
            f"uniform{runs}, unread events true with probability {self.noise}"
        )
