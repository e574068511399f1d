"""Coverage-biased random walks on a spec DFA, vectorised with numpy: the stated distribution P of
the statistical and robustness checks.

P, for one word from spec state q0 (all draws independent across words):

1. the length is uniform on ``min_length .. max_length``, or, with ``mean_length``, geometric:
   ``min_length - 1 + G`` with G geometric of mean ``mean_length - min_length + 1``, cut at
   ``max_length`` (a long tail well past the training length);
2. at each step, in spec state q, the next *transition* (q -> q') is drawn uniformly among the
   successors q' of q whose transition this word has used least so far (so every transition out
   of a state is taken early, however few event vectors trigger it);
3. an alphabet class leading to q' is drawn uniformly, then a minterm of that class uniformly (the
   values of the events the spec reads);
4. every event of the system that the spec does not read is true with probability ``noise``
   (a tracker must ignore them);
5. with ``run_mean`` > 1, the word comes in *runs*: after each fresh draw (2-3) the same read
   events repeat for a geometric number of steps of mean ``run_mean`` (the spec follows them
   wherever they lead), with the unread events redrawn at every step -- a robot's sensors report
   one situation for many steps, and a tracker must hold its state through the dwell.
"""

from __future__ import annotations

import numpy as np

from clare.verify.pair import Pair


class WalkSampler:
    """Draws words from P (module docstring) for one :class:`Pair`."""

    def __init__(self, pair: Pair, noise: float = 0.5) -> None:
        self.pair = pair
        self.noise = noise
        spec = pair.spec
        table = np.asarray(spec.table, dtype=np.int64)
        nq, nc = table.shape
        self.num_states = nq
        self.table = table
        # classes[q, t, :]: the classes taking q to t (padded with -1).
        per = [[np.flatnonzero(table[q] == t) for t in range(nq)] for q in range(nq)]
        width = max(len(c) for row in per for c in row)
        self.classes = np.full((nq, nq, width), -1, dtype=np.int64)
        self.num_classes_to = np.zeros((nq, nq), dtype=np.int64)
        for q in range(nq):
            for t in range(nq):
                self.classes[q, t, : len(per[q][t])] = per[q][t]
                self.num_classes_to[q, t] = len(per[q][t])
        self.successor = self.num_classes_to > 0
        reach = self.successor | np.eye(nq, dtype=bool)
        for _ in range(max(1, int(np.ceil(np.log2(max(nq, 2)))))):
            reach = reach | ((reach.astype(np.int64) @ reach.astype(np.int64)) > 0)
        #: 1 where q -> t leaves q's strongly connected component (see the module docstring).
        self.exits = (self.successor & ~(reach & reach.T)).astype(np.int32)
        # minterms[c, :]: the minterms of class c (padded with -1).
        class_of = np.asarray(spec.alphabet.class_of)
        members = [np.flatnonzero(class_of == c) for c in range(nc)]
        mwidth = max(len(m) for m in members)
        self.minterms = np.full((nc, mwidth), -1, dtype=np.int64)
        self.num_minterms = np.asarray([len(m) for m in members], dtype=np.int64)
        for c, m in enumerate(members):
            self.minterms[c, : len(m)] = m
        self.class_of = class_of.astype(np.int64)
        index = {e: i for i, e in enumerate(pair.events)}
        self.read_cols = np.asarray([index[e] for e in spec.alphabet.read], dtype=np.int64)
        read = set(spec.alphabet.read)
        self.unread_cols = np.asarray(
            [i for i, e in enumerate(pair.events) if e not in read], dtype=np.int64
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
        lengths = self.lengths(n, max_length, rng, min_length, mean_length)
        width = max_length if mean_length is None else int(lengths.max(initial=0))
        words = np.zeros((n, width, len(self.pair.events)), dtype=bool)
        counts = np.repeat(self.exits[None], n, axis=0)
        q = np.full(n, start_state, dtype=np.int64)
        rows = np.arange(n)
        m = np.zeros(n, dtype=np.int64)
        left = np.zeros(n, dtype=np.int64)  # steps the current run still repeats
        for i in range(width):
            used = counts[rows, q].astype(np.float64)
            used[~self.successor[q]] = np.inf
            target = np.argmin(used + rng.random(used.shape) * 0.5, axis=1)
            k = self.num_classes_to[q, target]
            cls = self.classes[q, target, (rng.random(n) * k).astype(np.int64)]
            fresh = self.minterms[cls, (rng.random(n) * self.num_minterms[cls]).astype(np.int64)]
            repeat = left > 0
            m = np.where(repeat, m, fresh)
            target = np.where(repeat, self.table[q, self.class_of[m]], target)
            counts[rows, q, target] += 1
            if run_mean > 1:
                left = np.where(repeat, left - 1, rng.geometric(1.0 / run_mean, size=n) - 1)
            bits = ((m[:, None] >> np.arange(len(self.read_cols))[None, :]) & 1).astype(bool)
            words[:, i, self.read_cols] = bits
            if len(self.unread_cols):
                words[:, i, self.unread_cols] = rng.random((n, len(self.unread_cols))) < self.noise
            q = target
        words[np.arange(width)[None, :] >= lengths[:, None]] = False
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
        words = np.zeros((n, width, len(self.pair.events)), dtype=bool)
        row = 0
        for w, _ in parts:
            words[row : row + len(w), : w.shape[1]] = w
            row += len(w)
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
        length = (f"length uniform on {min_length}..{max_length}" if mean_length is None else
                  f"length geometric with mean {mean_length:g} (at least {min_length}, cut at "
                  f"{max_length})")
        runs = (f", read events repeated in runs of geometric length, mean {run_mean:g}"
                if run_mean > 1 else "")
        return (
            f"coverage-biased walks (least-used transition first), {length}, class and minterm "
            f"uniform{runs}, unread events true with probability {self.noise}"
        )
