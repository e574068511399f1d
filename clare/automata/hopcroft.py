"""Hopcroft's DFA minimisation in plain Python: the reference a reader learns from.

Hopcroft, "An n log n algorithm for minimizing states in a finite automaton", Theory of Machines
and Computations, 1971, in the form Valmari ("Fast brief practical DFA minimization", IPL 112,
2012, section 2) expounds: start from the partition by output, keep a work list of *splitters*
(block, symbol), and let each splitter (S, c) cut every block B into the states that enter S on
c and those that do not. When B is cut in two, the smaller half is queued with every symbol:
if (B, c) was queued, both halves are (B keeps the larger one under its old id, so only the new
id needs adding); if not, B is stable against (B, c) already and one half suffices, since
splitting by the other adds nothing (Hopcroft's "process the smaller half" rule). Each state is
in a queued half at most log2(n) times, so the work is O(k n log n). With Moore outputs the
initial partition has one block per output; all of them are queued (Hopcroft leaves one out, a
constant saving that this reference forgoes for one branch less).

This module is what every minimisation test compares against (besides Moore's algorithm);
:mod:`clare.automata.minimize_fast` computes the same partition vectorised, for 10^6 states, and
:func:`clare.automata.minimize.partition` picks between them by size.
"""

from __future__ import annotations

import numpy as np

from clare.automata.table import Table


def partition(t: Table) -> np.ndarray:
    """The coarsest partition of ``t``'s states that respects outputs and transitions (the
    states of the minimal DFA, unreachable states included): ``block[q]``, blocks numbered by
    their smallest member (block 0 holds state 0)."""
    n, k = t.delta.shape
    delta = t.delta.tolist()
    # pre[c][q]: the states p with delta(p, c) = q (the transitions read backwards).
    pre: list[list[list[int]]] = [[[] for _ in range(n)] for _ in range(k)]
    for p in range(n):
        for c in range(k):
            pre[c][delta[p][c]].append(p)

    # The initial partition: one block per output, numbered by first appearance.
    number: dict[int, int] = {}
    block_of = [number.setdefault(out, len(number)) for out in t.outputs.tolist()]
    blocks: list[set[int]] = [set() for _ in number]
    for q, b in enumerate(block_of):
        blocks[b].add(q)
    # The work list of splitters, every initial block with every symbol (Hopcroft leaves one
    # out, any one: stability under the others and under Q implies it; keeping it costs one
    # pass over its predecessors and no branch). A pair is never in it twice (new blocks get
    # new ids).
    work = [(b, c) for b in range(len(blocks)) for c in range(k)]

    while work:
        s, c = work.pop()
        # X: the states that enter S on c, grouped by the block they are in.
        touched: dict[int, set[int]] = {}
        for q in blocks[s]:
            for p in pre[c][q]:
                touched.setdefault(block_of[p], set()).add(p)
        for b, inside in touched.items():
            if len(inside) == len(blocks[b]):
                continue  # B lies inside X: not cut
            outside = blocks[b] - inside
            small, large = (inside, outside) if len(inside) <= len(outside) else (outside, inside)
            new = len(blocks)
            blocks[b] = large
            blocks.append(small)
            for q in small:
                block_of[q] = new
            work.extend((new, a) for a in range(k))  # the smaller half, every symbol

    # Number the blocks by smallest member.
    rank = {b: i for i, b in enumerate(sorted(range(len(blocks)), key=lambda b: min(blocks[b])))}
    return np.fromiter((rank[b] for b in block_of), np.int64)
