"""Shortest paths: the laws a breadth-first search must satisfy."""

from __future__ import annotations

import numpy as np
from hypothesis import given

from clare.automata.paths import distance_to_accept, shortest_word
from clare.automata.strategies import automata


@given(automata())
def test_law_distance_to_accept_is_the_bellman_fixed_point(a):
    d, n, table = distance_to_accept(a), a.num_states, np.asarray(a.table)
    for q in range(n):
        best = min(int(d[t]) for t in table[q]) + 1
        assert d[q] == (0 if q in a.accepting else min(best, n))


@given(automata())
def test_law_shortest_word_reaches_its_state_and_none_is_shorter(a):
    table = np.asarray(a.table)
    level, seen, depth = {a.initial}, {a.initial: 0}, 0
    while level:                                   # the reference: levels of a plain BFS
        depth += 1
        level = {int(t) for q in level for t in table[q]} - set(seen)
        seen.update(dict.fromkeys(level, depth))
    for q in range(a.num_states):
        word = shortest_word(a, q)
        if q not in seen:
            assert word is None
        else:
            assert a.run(word)[-1] == q and len(word) == seen[q]
