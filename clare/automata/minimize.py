"""DFA minimisation under an observation: the public entry point.

The observation decides which states may be merged (see :mod:`clare.automata.table`): under
``labels`` (the default) a state's Moore output is (description, accepting), under ``acceptance``
just the accepting bit. States unreachable from the initial state are removed first, then
equivalent states are merged by Hopcroft's partition refinement (Hopcroft 1971):

- :mod:`clare.automata.hopcroft`, the plain algorithm in Python, for tables with at most
  :data:`PLAIN_MAX_TRANSITIONS` transitions (every task automaton: a handful of states);
- :mod:`clare.automata.minimize_fast`, the same partition vectorised with numpy, above it (the
  benchmarks' 10^3 to 10^6 states).

Both return the coarsest stable partition numbered by smallest member, so the choice never
changes a result (tests/automata/test_minimize.py checks both against Moore's algorithm).
"""

from __future__ import annotations

import numpy as np

from clare.automata import guards, hopcroft, minimize_fast
from clare.automata.automaton import Automaton, Edge
from clare.automata.table import Table, check_observe, lower, reachable, restrict

#: Tables with at most this many transitions (states x symbols) go to the plain Hopcroft: below
#: it, the vectorised engine's fixed cost per round (~0.1 ms of numpy calls) is more than the
#: whole plain run (measured on random tables, 2026-12-15: 30 states x 8 symbols 0.4 ms plain
#: vs 0.6 ms vectorised; 100 x 8: 1.8 ms vs 1.2 ms).
PLAIN_MAX_TRANSITIONS = 256


def partition(t: Table) -> np.ndarray:
    """The coarsest partition of ``t``'s states that respects outputs and transitions:
    ``block[q]``, numbered by smallest member (block 0 holds state 0), unreachable states
    included. Plain Hopcroft on small tables, the fast engine on large ones (module docstring).
    """
    if t.delta.size <= PLAIN_MAX_TRANSITIONS:
        return hopcroft.partition(t)
    return minimize_fast.partition(t)


def minimize_table(t: Table) -> tuple[Table, np.ndarray]:
    """Minimal DFA of a table: unreachable states removed, equivalent states merged.

    Returns the minimal table (states numbered by smallest original member) and ``block``, the
    minimal state of each original state (-1 for unreachable ones).
    """
    keep = reachable(t)
    sub, kept = restrict(t, keep) if not keep.all() else (t, np.arange(t.num_states))
    block_sub = partition(sub)
    _, rep = np.unique(block_sub, return_index=True)  # smallest member of each block
    out = Table(block_sub[sub.delta[rep]], int(block_sub[sub.initial]), sub.outputs[rep])
    block = np.full(t.num_states, -1)  # numpy's default integer: int64
    block[kept] = block_sub
    return out, block


def minimize(a: Automaton, observe: str = "labels") -> Automaton:
    """The minimal automaton equivalent to ``a`` under ``observe`` (``labels`` or
    ``acceptance``), with symbolic transitions.

    Each minimal state is represented by its smallest-index original state, whose name,
    description and paraphrases it keeps; states keep their original relative order. Edges are
    the representative's guards, redirected to blocks, with edges to the same target merged by
    :func:`clare.automata.guards.disjoin` (in order of first appearance); edges into unreachable
    states (which can never fire) are dropped. Minimising a minimal automaton returns it as is.
    """
    check_observe(observe)
    _, block = minimize_table(lower(a, observe))
    first: dict[int, int] = {}  # block -> its smallest member (the representative)
    for q, b in enumerate(block.tolist()):
        if b >= 0:
            first.setdefault(b, q)
    rep = [first[b] for b in range(len(first))]
    states = tuple(a.states[q] for q in rep)
    edges = []
    for q in rep:
        merged: dict[int, list[guards.Guard]] = {}
        for edge in a.edges[q]:
            # An edge into an unreachable state can never fire (its guard is unsatisfiable).
            if block[edge.target] >= 0:
                merged.setdefault(int(block[edge.target]), []).append(edge.guard)
        edges.append(tuple(
            # A lone guard is kept as written: disjoin would flatten a nested AnyOf, and
            # minimising a minimal automaton must return it as is.
            Edge(gs[0] if len(gs) == 1 else guards.disjoin(gs), t) for t, gs in merged.items()
        ))
    return Automaton(
        events=a.events,
        states=states,
        initial=int(block[a.initial]),
        edges=tuple(edges),
        task=a.task,
        task_paraphrases=a.task_paraphrases,
        name=a.name,
    )
