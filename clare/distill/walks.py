"""Coverage-guided random walks on a family of automata (thesis 4.1.3, Table 4.1).

The thesis code draws every event bit as an independent fair coin. With n events that exercises a
transition whose guard needs k specific bits only 2^-k of the time, and a state that is only
reached through such a transition is seldom visited at all. Here each step instead

1. picks an *alphabet class* c of the automaton (a set of event vectors every state treats alike,
   see :class:`clare.automata.automaton.Alphabet`) at the current state q: with probability
   ``dwell`` one whose transition is a self-loop ("nothing relevant happens"), otherwise one
   weighted towards the (q, c) pairs seen least so far (coverage-guided);
2. draws a concrete event vector uniformly from the minterms of c over the events the guards read;
3. gives every other event of the family (events this automaton never reads, or does not even
   declare) random values: all false with probability ``quiet``, else fair coins.

Three kinds of walk widen this to cover what the verifier (and a robot) feeds a tracker
(docs/distill.md, *Robustness*): a fraction ``runs`` of the walks repeats the previous event
vector exactly with probability 1 - 1/run_mean at each step (long runs of one vector: without
them a GRU drifts under a held input); a fraction ``spread`` moves like
:mod:`clare.automata.walks` (least-used transition of the walk first, the same step the
verifier's walks and the Hypothesis strategy take; unread events fair coins);
a fraction ``long`` is longer than ``max_length`` (up to ``long_length``).

Walk lengths are uniform in [min_length, max_length] (long walks: max_length + 1 ..
long_length); a fraction ``random_start`` of the walks
starts in a uniformly chosen reachable state instead of the initial one (those walks are the ones
trained with an NL-initialised h0, thesis 4.5). Everything is driven by one ``numpy`` Generator.

The result is a :class:`WalkBatch` of padded arrays in the family's event and state order, plus a
:class:`Coverage` report of the (state, class) and (state, successor) pairs exercised.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from clare.automata.automaton import Automaton
from clare.automata.table import bfs_order, lower
from clare.automata.walks import TransitionTables, least_used_step, rng_choosers
from clare.errors import DistillError


@dataclass(frozen=True)
class WalkConfig:
    """How walks are drawn. ``walks`` counts walks per automaton."""

    walks: int = 1000
    min_length: int = 3
    max_length: int = 16
    dwell: float = 0.3
    quiet: float = 0.5
    random_start: float = 0.25
    #: fraction of walks whose event vectors come in *runs*: each step repeats the previous
    #: vector exactly with probability 1 - 1/run_mean (what a robot's sensors give over hundreds
    #: of steps; without them a tracker drifts on repeated inputs, docs/distill.md)
    runs: float = 0.3
    run_mean: float = 6.0
    #: fraction of walks that move like the verifier's walks: least-used *transition* of this
    #: walk first, unread events fair coins
    spread: float = 0.3
    #: fraction of walks with lengths uniform on max_length + 1 .. long_length (none if
    #: long_length <= max_length); training batches them separately, at equal step cost
    long: float = 0.25
    long_length: int = 64

    def __post_init__(self) -> None:
        if self.walks < 1:
            raise DistillError(f"walks per automaton must be >= 1, got {self.walks}")
        if not 1 <= self.min_length <= self.max_length:
            raise DistillError(
                f"walk lengths need 1 <= min ({self.min_length}) <= max ({self.max_length})"
            )
        if self.run_mean < 1:
            raise DistillError(f"run_mean must be >= 1, got {self.run_mean}")
        for name in ("dwell", "quiet", "random_start", "runs", "spread", "long"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise DistillError(f"{name} must be a probability, got {value}")


@dataclass(frozen=True)
class WalkBatch:
    """Padded walks. N walks, T = longest length, E family events.

    - ``task[N]``: index of the walk's automaton in the family;
    - ``states[N, T+1]``: local state indices (of that automaton), start state first, -1 padding;
    - ``events[N, T, E]``: event vectors in family event order (False padding);
    - ``lengths[N]``: number of events of each walk;
    - ``random_start[N]``: the walk starts away from the automaton's initial state.
    """

    task: np.ndarray
    states: np.ndarray
    events: np.ndarray
    lengths: np.ndarray
    random_start: np.ndarray

    def __len__(self) -> int:
        return int(self.task.shape[0])

    def subset(self, index: np.ndarray) -> WalkBatch:
        return WalkBatch(self.task[index], self.states[index], self.events[index],
                         self.lengths[index], self.random_start[index])

    @staticmethod
    def concat(parts: Sequence[WalkBatch]) -> WalkBatch:
        T = max(p.events.shape[1] for p in parts)
        E = parts[0].events.shape[2]

        def pad(x: np.ndarray, width: int, fill: object) -> np.ndarray:
            if x.shape[1] == width:
                return x
            shape = (x.shape[0], width - x.shape[1], *x.shape[2:])
            return np.concatenate([x, np.full(shape, fill, dtype=x.dtype)], axis=1)

        return WalkBatch(
            np.concatenate([p.task for p in parts]),
            np.concatenate([pad(p.states, T + 1, -1) for p in parts]),
            np.concatenate([pad(p.events, T, False) for p in parts]).reshape(-1, T, E),
            np.concatenate([p.lengths for p in parts]),
            np.concatenate([p.random_start for p in parts]),
        )


@dataclass(frozen=True)
class Coverage:
    """Transition coverage of a set of walks on one automaton (reachable states only)."""

    name: str
    classes_covered: int
    classes_total: int
    successors_covered: int
    successors_total: int
    states_visited: int
    states_reachable: int

    @property
    def class_ratio(self) -> float:
        return self.classes_covered / max(self.classes_total, 1)

    @property
    def successor_ratio(self) -> float:
        return self.successors_covered / max(self.successors_total, 1)

    def to_dict(self) -> dict[str, object]:
        return {
            "automaton": self.name,
            "state_class_pairs": [self.classes_covered, self.classes_total],
            "state_successor_pairs": [self.successors_covered, self.successors_total],
            "states": [self.states_visited, self.states_reachable],
        }


class Sampler:
    """Per-automaton tables for drawing event vectors of a given class."""

    def __init__(self, a: Automaton, family_events: Sequence[str]) -> None:
        self.a = a
        pos = {e: i for i, e in enumerate(family_events)}
        missing = [e for e in a.events if e not in pos]
        if missing:
            raise DistillError(f"automaton {a.name!r}: events {missing} are not in the family")
        self.read_pos = np.array([pos[e] for e in a.alphabet.read], dtype=np.int64)
        self.n_family = len(family_events)
        self.free = np.ones(self.n_family, dtype=bool)
        self.free[self.read_pos] = False
        class_of = np.asarray(a.alphabet.class_of)
        self.class_of = class_of
        self.table = np.asarray(a.table)
        self.reach = bfs_order(lower(a)).tolist()  # reachable states, BFS order
        self.loops = [np.flatnonzero(self.table[q] == q) for q in range(a.num_states)]
        #: the least-used-transition tables (clare.automata.walks), for the *spread* walks;
        #: ``targets[q]``: the successors of q, ``to[q][t]``: the classes taking q to t
        self.tables = TransitionTables(a)
        self.minterms = self.tables.minterms
        self.targets = self.tables.targets
        self.to = self.tables.to

    def classify(self, v: np.ndarray) -> int:
        """The alphabet class of one family event vector."""
        bits = v[self.read_pos].astype(np.int64)
        return int(self.class_of[int((bits << np.arange(len(bits))).sum())])

    def vector(self, c: int, rng: np.random.Generator, quiet: float) -> np.ndarray:
        v = np.zeros(self.n_family, dtype=bool)
        if rng.random() >= quiet:
            v[self.free] = rng.random(int(self.free.sum())) < 0.5
        m = int(rng.choice(self.minterms[c]))
        bits = ((m >> np.arange(len(self.read_pos))) & 1).astype(bool)
        v[self.read_pos] = bits
        return v


def random_walks(
    automata: Sequence[Automaton],
    family_events: Sequence[str],
    config: WalkConfig,
    rng: np.random.Generator,
) -> tuple[WalkBatch, list[Coverage]]:
    """``config.walks`` coverage-guided walks on each automaton (module docstring)."""
    parts = []
    reports = []
    for j, a in enumerate(automata):
        batch, cov = _walks_one(j, a, family_events, config, rng)
        parts.append(batch)
        reports.append(cov)
    return WalkBatch.concat(parts), reports


def _walks_one(
    j: int, a: Automaton, family_events: Sequence[str], config: WalkConfig,
    rng: np.random.Generator,
) -> tuple[WalkBatch, Coverage]:
    s = Sampler(a, family_events)
    n, T, C = config.walks, config.max_length, a.alphabet.size
    counts = np.zeros((a.num_states, C), dtype=np.int64)
    states = np.full((n, T + 1), -1, dtype=np.int32)
    events = np.zeros((n, T, s.n_family), dtype=bool)
    lengths = rng.integers(config.min_length, config.max_length + 1, size=n)
    if config.long_length > config.max_length and config.long > 0:
        longs = rng.random(n) < config.long
        lengths[longs] = rng.integers(config.max_length + 1, config.long_length + 1,
                                      size=int(longs.sum()))
        T = max(T, int(lengths.max()))
        states = np.full((n, T + 1), -1, dtype=np.int32)
        events = np.zeros((n, T, s.n_family), dtype=bool)
    starts_random = rng.random(n) < config.random_start
    in_runs = rng.random(n) < config.runs
    spread = rng.random(n) < config.spread
    repeat = 1.0 - 1.0 / config.run_mean
    choosers = rng_choosers(rng)
    for k in range(n):
        q = int(rng.choice(s.reach)) if starts_random[k] else a.initial
        states[k, 0] = q
        used: dict[tuple[int, int], int] = {}
        for t in range(int(lengths[k])):
            if in_runs[k] and t > 0 and rng.random() < repeat:
                events[k, t] = events[k, t - 1]  # the same vector again: a run
                c = s.classify(events[k, t])
            elif spread[k]:  # the verifier's moves: least-used transition of this walk
                _, c = least_used_step(s.tables, q, used, *choosers)
                events[k, t] = s.vector(c, rng, 0.0)
            else:
                loops = s.loops[q]
                if len(loops) and rng.random() < config.dwell:
                    c = int(rng.choice(loops))
                else:
                    w = 1.0 / (1.0 + counts[q])
                    c = int(rng.choice(C, p=w / w.sum()))
                events[k, t] = s.vector(c, rng, config.quiet)
            counts[q, c] += 1
            q = int(s.table[q, c])
            states[k, t + 1] = q
    random_start = starts_random & (states[:, 0] != a.initial)
    return (
        WalkBatch(np.full(n, j, dtype=np.int32), states, events, lengths.astype(np.int32),
                  random_start),
        coverage(a, states, events, family_events, name=a.name or f"automaton {j}"),
    )


def coverage(
    a: Automaton, states: np.ndarray, events: np.ndarray, family_events: Sequence[str],
    name: str = "",
) -> Coverage:
    """Which (state, class) and (state, successor) pairs of reachable states the walks exercise.

    ``states[N, T+1]`` local indices with -1 padding, ``events[N, T, E]`` in family order."""
    pos = {e: i for i, e in enumerate(family_events)}
    local = events[..., [pos[e] for e in a.events]] if a.events else events[..., :0]
    valid = (states[:, :-1] >= 0) & (states[:, 1:] >= 0)
    q = states[:, :-1][valid]
    c = a.classify(local[valid]) if len(q) else np.zeros(0, dtype=np.int64)
    reach = bfs_order(lower(a)).tolist()
    table = np.asarray(a.table)
    class_pairs = {(int(x), int(y)) for x, y in zip(q, c, strict=True)}
    succ_pairs = {(int(x), int(table[x, y])) for x, y in class_pairs}
    total_classes = len(reach) * a.alphabet.size
    total_succ = len({(x, int(t)) for x in reach for t in table[x]})
    visited = {int(x) for x in states[states >= 0]}
    return Coverage(name, len(class_pairs), total_classes, len(succ_pairs), total_succ,
                    len(visited & set(reach)), len(reach))
