"""Automaton <-> networkx: the round trip is the identity, and the graph is what it says."""

from __future__ import annotations

import networkx as nx
import pytest
from hypothesis import given

from clare.automata import guards
from clare.automata.automaton import Automaton
from clare.automata.canonical import content_hash
from clare.automata.strategies import automata
from clare.errors import AutomatonError


@given(automata())
def test_law_networkx_round_trip_is_the_identity(a):
    back = Automaton.from_networkx(a.to_networkx())
    assert back == a
    assert content_hash(back) == content_hash(a)


def test_graph_has_one_node_per_state_and_one_edge_per_transition(flag_return):
    g = flag_return.to_networkx()
    assert isinstance(g, nx.MultiDiGraph)
    assert list(g.nodes) == [s.name for s in flag_return.states]
    assert g.number_of_edges() == sum(len(e) for e in flag_return.edges)
    initial = [n for n, d in g.nodes(data=True) if d["initial"]]
    assert initial == [flag_return.states[flag_return.initial].name]
    assert {n for n, d in g.nodes(data=True) if d["accepting"]} == {
        s.name for s in flag_return.states if s.accepting}
    for q, edges in enumerate(flag_return.edges):
        src = flag_return.states[q].name
        for order, edge in enumerate(edges):
            dst = flag_return.states[edge.target].name
            assert any(d["order"] == order and d["guard"] == edge.guard
                       and d["label"] == guards.to_label(edge.guard)
                       for d in g.get_edge_data(src, dst).values())
    # networkx's own algorithms see the automaton's reachability
    assert nx.descendants(g, initial[0]) | {initial[0]} == set(g.nodes)


def test_graph_without_exactly_one_initial_state_is_refused(flag_return):
    g = flag_return.to_networkx()
    for n in g.nodes:
        g.nodes[n]["initial"] = False
    with pytest.raises(AutomatonError, match="initial"):
        Automaton.from_networkx(g)
