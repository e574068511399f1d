import itertools
import re

from hypothesis import given, settings
from hypothesis import strategies as st

from clare.automata import guards as g
from clare.automata.automaton import Automaton, Edge, State
from clare.automata.canonical import canonical, canonical_dict, content_hash
from clare.automata.equivalence import find_counterexample
from clare.automata.strategies import automata

from .helpers import all_steps, distinguishable, output, reachable, run, successor

OBSERVE = st.sampled_from(("labels", "acceptance"))


def _rewrite(guard: g.Guard) -> g.Guard:
    """The same predicate written differently: double negation and a redundant conjunction."""
    return g.AllOf((g.Not(g.Not(guard)), g.AnyOf((g.Has("a"), g.NotHas("a")))))


@st.composite
def renamed_and_reordered(draw, a: Automaton) -> Automaton:
    """``a`` with states renamed and permuted, events redeclared in another order (plus an event
    nothing reads), and every guard rewritten, one edge split in two."""
    n = a.num_states
    perm = draw(st.permutations(range(n)))  # new position -> old index
    new_of = {old: new for new, old in enumerate(perm)}
    states = tuple(
        State(f"renamed_{draw(st.integers(0, 10**6))}_{i}", a.states[old].description,
              a.states[old].accepting)
        for i, old in enumerate(perm)
    )
    edges = []
    for old in perm:
        row = []
        for e in a.edges[old]:
            guard = _rewrite(e.guard)
            if draw(st.booleans()):
                row += [Edge(g.AllOf((guard, g.Has("b"))), new_of[e.target]),
                        Edge(g.AllOf((guard, g.NotHas("b"))), new_of[e.target])]
            else:
                row.append(Edge(guard, new_of[e.target]))
        edges.append(tuple(row))
    events = tuple(draw(st.permutations(a.events))) + ("never_read",)
    return Automaton(events, states, new_of[a.initial], tuple(edges), name="other")


@settings(max_examples=50, deadline=None)
@given(st.data(), OBSERVE)
def test_hash_invariant_under_renaming_and_reordering(data, observe):
    a = data.draw(automata())
    b = data.draw(renamed_and_reordered(a))
    assert content_hash(a, observe) == content_hash(b, observe)
    assert canonical_dict(a, observe) == canonical_dict(b, observe)


@settings(max_examples=60, deadline=None)
@given(automata(max_states=4), automata(max_states=4), OBSERVE)
def test_hash_equal_exactly_when_equivalent(a, b, observe):
    same = content_hash(a, observe) == content_hash(b, observe)
    assert same == (find_counterexample(a, b, observe) is None)


@settings(max_examples=50, deadline=None)
@given(automata(), st.lists(st.frozensets(st.sampled_from("abc")), max_size=8), OBSERVE)
def test_canonical_is_minimal_bfs_numbered_and_equivalent(a, word, observe):
    c = canonical(a, observe)
    assert c.initial == 0
    assert output(c, run(c, word)[-1], observe) == output(a, run(a, word)[-1], observe)
    assert canonical(c, observe) == c
    # Minimal: every state reachable, every two states told apart by some word.
    assert reachable(c) == list(range(c.num_states))
    diff = distinguishable(c, observe)
    assert all((p, q) in diff for p, q in itertools.combinations(range(c.num_states), 2))
    # Breadth-first numbering: each state's BFS distance is non-decreasing with its index.
    dist = {0: 0}
    frontier = [0]
    while frontier:
        nxt = []
        for q in frontier:
            for step in all_steps(c.events):
                t = successor(c, q, step)
                if t not in dist:
                    dist[t] = dist[q] + 1
                    nxt.append(t)
        frontier = nxt
    assert [dist[q] for q in range(c.num_states)] == sorted(dist.values())


def test_hash_format_and_observation(flag_return):
    h = content_hash(flag_return)
    assert re.fullmatch(r"sha256:[0-9a-f]{64}", h)
    assert h != content_hash(flag_return, "acceptance")
    # Descriptions enter the labels hash only.
    states = list(flag_return.states)
    states[0] = State("explore", "Search everywhere for the flag.")
    other = Automaton(flag_return.events, tuple(states), 0, flag_return.edges)
    assert content_hash(other) != h
    assert content_hash(other, "acceptance") == content_hash(flag_return, "acceptance")
    # Events nothing depends on do not enter it.
    assert canonical_dict(flag_return)["events"] == ["flag_dropped", "found_flag", "on_base"]
