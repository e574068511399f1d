"""The automaton IR: the immutable contract between every stage of clare (thesis 2.2, 4.1.1).

An :class:`Automaton` is A = (Q, Sigma, delta, q0, F) whose transitions stay symbolic: each state
has an ordered tuple of :class:`Edge` whose guards are pairwise disjoint and together exhaustive,
so exactly one edge fires for every event vector v in {0,1}^n (n = ``len(events)``, declared order).

For algorithms it is lowered to an explicit table over *alphabet classes*: the minterms over the
events that some guard really depends on, merged where no state can tell them apart. A task that
declares 64 events but reads 3 costs 2^3 columns, not 2^64.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from clare.automata.guards import Guard, evaluate_columns, events_read
from clare.errors import AutomatonError, LimitExceeded

#: Most distinct events the guards of one automaton may read (the explicit table has 2^this rows).
MAX_READ_EVENTS = 20
#: Most cells (states x minterms) evaluated when lowering to the explicit table.
MAX_LOWERING_CELLS = 1 << 27


@dataclass(frozen=True)
class State:
    """A sub-task: its name, its natural-language description, and whether it accepts."""

    name: str
    description: str
    accepting: bool = False
    paraphrases: tuple[str, ...] = ()


@dataclass(frozen=True)
class Edge:
    """One symbolic transition: when ``guard`` holds, go to state index ``target``."""

    guard: Guard
    target: int


@dataclass(frozen=True)
class Alphabet:
    """The alphabet classes of an automaton.

    ``read`` are the events some transition depends on, in declared order; a minterm m is an
    integer whose bit i is the value of ``read[i]``. ``class_of[m]`` is m's class; classes are
    numbered by their smallest minterm, and ``representatives[c]`` is that smallest minterm as the
    set of events true in it.
    """

    read: tuple[str, ...]
    class_of: np.ndarray = field(compare=False, repr=False)
    representatives: tuple[frozenset[str], ...]

    @property
    def size(self) -> int:
        return len(self.representatives)


@dataclass(frozen=True)
class Automaton:
    """An immutable DFA whose states carry sub-task descriptions (see module docstring)."""

    events: tuple[str, ...]
    states: tuple[State, ...]
    initial: int
    edges: tuple[tuple[Edge, ...], ...]
    task: str = ""
    task_paraphrases: tuple[str, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        n = len(self.states)
        if n == 0:
            raise AutomatonError("an automaton needs at least one state")
        if len(self.edges) != n:
            raise AutomatonError(f"{len(self.edges)} edge lists for {n} states")
        if not 0 <= self.initial < n:
            raise AutomatonError(f"initial state index {self.initial} out of range")
        if len(set(self.events)) != len(self.events):
            raise AutomatonError("duplicate event names")
        if len({s.name for s in self.states}) != n:
            raise AutomatonError("duplicate state names")
        known = set(self.events)
        for q, edges in enumerate(self.edges):
            for edge in edges:
                if not 0 <= edge.target < n:
                    raise AutomatonError(f"state {self.states[q].name!r}: target out of range")
                unknown = events_read(edge.guard) - known
                if unknown:
                    raise AutomatonError(
                        f"state {self.states[q].name!r} reads undeclared events {sorted(unknown)}"
                    )

    # -- names and indices -------------------------------------------------------------------

    @property
    def num_states(self) -> int:
        return len(self.states)

    @cached_property
    def _state_index(self) -> dict[str, int]:
        return {s.name: i for i, s in enumerate(self.states)}

    @cached_property
    def _event_index(self) -> dict[str, int]:
        return {e: i for i, e in enumerate(self.events)}

    def state_index(self, name: str | int) -> int:
        """Index of a state given by name (or an index, checked)."""
        if isinstance(name, int | np.integer):
            if not 0 <= int(name) < self.num_states:
                raise AutomatonError(f"state index {name} out of range")
            return int(name)
        try:
            return self._state_index[name]
        except KeyError:
            raise AutomatonError(f"no state named {name!r}") from None

    def event_index(self, name: str) -> int:
        try:
            return self._event_index[name]
        except KeyError:
            raise AutomatonError(f"no event named {name!r}") from None

    @property
    def accepting(self) -> frozenset[int]:
        return frozenset(i for i, s in enumerate(self.states) if s.accepting)

    # -- lowering to the explicit table ------------------------------------------------------

    @cached_property
    def _lowered(self) -> tuple[Alphabet, np.ndarray]:
        return _lower(self)

    @property
    def alphabet(self) -> Alphabet:
        """The alphabet classes (see :class:`Alphabet`)."""
        return self._lowered[0]

    @property
    def table(self) -> np.ndarray:
        """``table[q, c]``: the successor of state q on class c (int32, read-only)."""
        return self._lowered[1]

    def vector(self, step: StepLike) -> np.ndarray:
        """One step as a bool vector over ``events`` in declared order."""
        return self.vectors([step])[0]

    def vectors(self, steps: Iterable[StepLike]) -> np.ndarray:
        """Steps (each a set/sequence of true event names, a mapping, or a bool vector) as a
        (T, n) bool array."""
        rows = [self._as_vector(s) for s in steps]
        if not rows:
            return np.zeros((0, len(self.events)), dtype=bool)
        return np.stack(rows)

    def _as_vector(self, step: StepLike) -> np.ndarray:
        n = len(self.events)
        if isinstance(step, np.ndarray) and step.dtype != object:
            if step.shape != (n,):
                raise AutomatonError(f"event vector of shape {step.shape}, expected ({n},)")
            return step.astype(bool)
        if isinstance(step, Mapping):
            out = np.zeros(n, dtype=bool)
            for e, val in step.items():
                out[self.event_index(e)] = bool(val)
            return out
        items = list(step)
        if items and all(isinstance(x, bool | np.bool_ | int) for x in items) and len(items) == n:
            return np.asarray(items, dtype=bool)
        out = np.zeros(n, dtype=bool)
        for e in items:
            if not isinstance(e, str):
                raise AutomatonError(f"a step is a set of event names, got {e!r}")
            out[self.event_index(e)] = True
        return out

    def classify(self, vectors: np.ndarray) -> np.ndarray:
        """Alphabet class of each row of a (B, n) bool array of event vectors."""
        alphabet = self.alphabet
        vectors = np.asarray(vectors, dtype=bool)
        minterm = np.zeros(vectors.shape[:-1], dtype=np.int64)
        for bit, e in enumerate(alphabet.read):
            minterm |= vectors[..., self._event_index[e]].astype(np.int64) << bit
        return alphabet.class_of[minterm]

    # -- other representations ---------------------------------------------------------------

    def to_networkx(self):  # noqa: ANN201 - networkx is imported lazily
        """This automaton as a ``networkx.MultiDiGraph`` (:mod:`clare.automata.nx`)."""
        from clare.automata.nx import to_networkx

        return to_networkx(self)

    @staticmethod
    def from_networkx(graph) -> Automaton:  # noqa: ANN001
        """The automaton of a graph written by :meth:`to_networkx`."""
        from clare.automata.nx import from_networkx

        return from_networkx(graph)

    # -- running -----------------------------------------------------------------------------

    def step(self, q: int | str, v: StepLike) -> int:
        """delta(q, v): the successor of state ``q`` on one event vector."""
        c = int(self.classify(self.vector(v)[None, :])[0])
        return int(self.table[self.state_index(q), c])

    def batch_step(self, q: np.ndarray, vectors: np.ndarray) -> np.ndarray:
        """Vectorised delta: B states and a (B, n) bool array of event vectors -> B successors."""
        return self.table[np.asarray(q, dtype=np.int64), self.classify(vectors)]

    def run(self, word: Iterable[StepLike], start: int | str | None = None) -> list[int]:
        """The state sequence of a word, start state first (length ``len(word) + 1``)."""
        q = self.initial if start is None else self.state_index(start)
        vecs = self.vectors(word)
        classes = self.classify(vecs) if len(vecs) else np.zeros(0, dtype=np.int64)
        out = [q]
        for c in classes:
            q = int(self.table[q, c])
            out.append(q)
        return out

    def names(self, indices: Iterable[int]) -> list[str]:
        return [self.states[i].name for i in indices]


StepLike = Iterable[str] | Mapping[str, bool] | Sequence[bool] | np.ndarray


def _lower(a: Automaton) -> tuple[Alphabet, np.ndarray]:
    """Evaluate every state's edges on every minterm of the events read, check that exactly one
    edge fires, drop events no transition depends on, and merge indistinguishable minterms."""
    read_syntactic = set()
    for edges in a.edges:
        for edge in edges:
            read_syntactic |= events_read(edge.guard)
    read = [e for e in a.events if e in read_syntactic]
    if len(read) > MAX_READ_EVENTS:
        raise LimitExceeded(
            f"the guards read {len(read)} distinct events; at most {MAX_READ_EVENTS} are supported",
            hint="split the task, or drop events no transition needs",
        )
    size = 1 << len(read)
    if size * a.num_states > MAX_LOWERING_CELLS:
        raise LimitExceeded(
            f"{a.num_states} states x 2^{len(read)} minterms is too large to tabulate"
        )
    m = np.arange(size, dtype=np.int64)
    columns = {e: ((m >> i) & 1).astype(bool) for i, e in enumerate(read)}
    full = np.empty((a.num_states, size), dtype=np.int32)
    for q, edges in enumerate(a.edges):
        fired = np.zeros(size, dtype=np.int32)
        target = np.zeros(size, dtype=np.int32)
        for edge in edges:
            hit = evaluate_columns(edge.guard, columns, size)
            fired += hit
            target[hit] = edge.target
        if (fired != 1).any():
            bad = int(np.flatnonzero(fired != 1)[0])
            true_events = sorted(e for i, e in enumerate(read) if (bad >> i) & 1)
            what = "no edge" if fired[bad] == 0 else f"{int(fired[bad])} edges"
            raise AutomatonError(
                f"state {a.states[q].name!r}: {what} for events {true_events}; "
                "guards must be disjoint and exhaustive"
            )
        full[q] = target

    # Drop events on which no column depends: flipping the bit never changes any successor.
    keep = []
    for i in range(len(read)):
        flipped = m ^ (1 << i)
        if (full[:, m] != full[:, flipped]).any():
            keep.append(i)
    if len(keep) < len(read):
        sub = np.zeros(1 << len(keep), dtype=np.int64)
        for j, i in enumerate(keep):
            sub |= ((np.arange(1 << len(keep)) >> j) & 1) << i
        full = full[:, sub]
        read = [read[i] for i in keep]
        size = 1 << len(read)

    # Merge minterms that every state treats alike; number classes by smallest minterm.
    _, first, inverse = np.unique(full.T, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    class_of = rank[inverse].astype(np.int32)
    reps = sorted(first.tolist())
    table = np.ascontiguousarray(full[:, reps])
    table.setflags(write=False)
    class_of.setflags(write=False)
    representatives = tuple(
        frozenset(e for i, e in enumerate(read) if (r >> i) & 1) for r in reps
    )
    return Alphabet(tuple(read), class_of, representatives), table
