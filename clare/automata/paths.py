"""Shortest paths over an automaton's explicit table (breadth-first search).

:func:`distance_to_accept` is the number of steps from each state to an accepting state: the
progress measure of the policy's sub-task rewards, and (finite or not) the DSL check that every
reachable state can still complete the task. :func:`shortest_word` is a witness word from the
initial state to a state, or None, as mvcisback/dfa's queries return a witness or None.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from clare.automata.automaton import Automaton


def distance_to_accept(automaton: Automaton) -> np.ndarray:
    """``d[q]``: fewest steps from state q to an accepting state; ``num_states`` (more than any
    real distance) where none is reachable. Backwards BFS from every accepting state."""
    n = automaton.num_states
    preds: list[set[int]] = [set() for _ in range(n)]
    for q, row in enumerate(np.asarray(automaton.table)):
        for t in set(row.tolist()):
            preds[t].add(q)
    d = np.full(n, n, dtype=np.int64)
    todo: deque[int] = deque()
    for q in automaton.accepting:
        d[q] = 0
        todo.append(q)
    while todo:
        q = todo.popleft()
        for p in preds[q]:
            if d[p] > d[q] + 1:
                d[p] = d[q] + 1
                todo.append(p)
    return d


def shortest_word(automaton: Automaton, target: int) -> list[frozenset[str]] | None:
    """A shortest word from the initial state to ``target`` (each step the set of true events,
    over the alphabet's class representatives); None when ``target`` is unreachable."""
    table = np.asarray(automaton.table)
    reps = automaton.alphabet.representatives
    prev: dict[int, tuple[int, int] | None] = {automaton.initial: None}
    todo = deque([automaton.initial])
    while todo and target not in prev:
        q = todo.popleft()
        for c, t in enumerate(table[q].tolist()):
            if t not in prev:
                prev[t] = (q, c)
                todo.append(t)
    if target not in prev:
        return None
    word = []
    q = target
    while prev[q] is not None:
        p, c = prev[q]
        word.append(reps[c])
        q = p
    return word[::-1]
