"""The automaton as a networkx graph, for users who analyse automata with networkx.

:func:`to_networkx` gives a ``MultiDiGraph``: one node per state, named by the state's name, with
``description``, ``accepting``, ``initial`` and ``paraphrases``; one edge per symbolic transition,
in order, with ``guard`` (the :mod:`clare.automata.guards` value), ``label`` (readable text) and
``order`` (its position, since the first matching edge of a state is the one that fires). The
graph's attributes carry ``events``, ``task``, ``task_paraphrases`` and ``name``.
:func:`from_networkx` reads such a graph back through the IR's constructor, so its checks
(declared events, targets in range) apply. networkx is imported only here.
"""

from __future__ import annotations

from typing import Any

from clare.automata import guards
from clare.automata.automaton import Automaton, Edge, State
from clare.errors import AutomatonError


def to_networkx(a: Automaton) -> Any:
    """``a`` as a ``networkx.MultiDiGraph`` (see module docstring)."""
    import networkx as nx

    g = nx.MultiDiGraph(events=a.events, task=a.task, task_paraphrases=a.task_paraphrases,
                        name=a.name)
    for i, s in enumerate(a.states):
        g.add_node(s.name, description=s.description, accepting=s.accepting,
                   initial=i == a.initial, paraphrases=s.paraphrases)
    for q, edges in enumerate(a.edges):
        for order, edge in enumerate(edges):
            g.add_edge(a.states[q].name, a.states[edge.target].name, guard=edge.guard,
                       label=guards.to_label(edge.guard), order=order)
    return g


def from_networkx(g: Any) -> Automaton:
    """The automaton of a graph written by :func:`to_networkx` (or built the same way)."""
    names = list(g.nodes)
    initial = [n for n in names if g.nodes[n].get("initial")]
    if len(initial) != 1:
        raise AutomatonError(f"the graph marks {len(initial)} initial states; it needs exactly 1")
    index = {n: i for i, n in enumerate(names)}
    states = tuple(State(str(n), g.nodes[n].get("description", ""),
                         bool(g.nodes[n].get("accepting", False)),
                         tuple(g.nodes[n].get("paraphrases", ()))) for n in names)
    edges = []
    for n in names:
        out = sorted(g.out_edges(n, data=True), key=lambda e: e[2].get("order", 0))
        try:
            edges.append(tuple(Edge(e[2]["guard"], index[e[1]]) for e in out))
        except KeyError:
            raise AutomatonError(f"an edge of state {n!r} has no 'guard'") from None
    return Automaton(events=tuple(g.graph.get("events", ())), states=states,
                     initial=index[initial[0]], edges=tuple(edges),
                     task=g.graph.get("task", ""),
                     task_paraphrases=tuple(g.graph.get("task_paraphrases", ())),
                     name=g.graph.get("name", ""))
