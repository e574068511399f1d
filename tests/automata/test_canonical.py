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


# The canonical JSON is a contract: every stage names its automaton by its hash, so the text
# is pinned here, written out by hand from the module's definition (not by the code).
FLAG_RETURN_CANONICAL = (
    '{"delta":[[0,0,1,1,0,0,1,1],[1,0,1,0,2,2,2,2],[2,2,2,2,2,2,2,2]],'
    '"events":["flag_dropped","found_flag","on_base"],"format":"clare.canonical/1",'
    '"initial":0,"observe":"labels","states":['
    '{"accepting":false,"description":"Explore the environment to find the flag."},'
    '{"accepting":false,"description":"Navigate back to base with the flag."},'
    '{"accepting":true,"description":"Stay idle at base."}]}'
)


def test_canonical_json_and_hash_of_the_thesis_task_are_pinned(flag_return):
    import hashlib

    from clare.automata.canonical import canonical_json

    assert canonical_json(flag_return) == FLAG_RETURN_CANONICAL
    # "labels" is every function's default observation
    assert canonical(flag_return) == canonical(flag_return, "labels")
    assert canonical_dict(flag_return) == canonical_dict(flag_return, "labels")
    assert content_hash(flag_return) == content_hash(flag_return, "labels")
    digest = hashlib.sha256(FLAG_RETURN_CANONICAL.encode("utf-8")).hexdigest()
    assert content_hash(flag_return) == f"sha256:{digest}"
    acceptance = canonical_json(flag_return, "acceptance")
    assert acceptance == (
        '{"delta":[[0,0,1,1,0,0,1,1],[1,0,1,0,2,2,2,2],[2,2,2,2,2,2,2,2]],'
        '"events":["flag_dropped","found_flag","on_base"],"format":"clare.canonical/1",'
        '"initial":0,"observe":"acceptance","states":['
        '{"accepting":false},{"accepting":false},{"accepting":true}]}')


def test_canonical_json_keeps_unicode_as_is_and_hashes_its_utf8(flag_return):
    import hashlib

    from clare.automata.canonical import canonical_json

    states = list(flag_return.states)
    states[2] = State("idle_at_base", "Warte an der Basis, bis zur Tür.", accepting=True)
    a = Automaton(flag_return.events, tuple(states), 0, flag_return.edges)
    text = canonical_json(a)
    assert '"description":"Warte an der Basis, bis zur Tür."' in text
    assert content_hash(a) == "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def test_minterm_table_needs_every_event_the_automaton_reads(flag_return):
    import pytest

    from clare.automata.canonical import minterm_table

    with pytest.raises(ValueError, match=r"events \['on_base'\] are read but not given"):
        minterm_table(flag_return, ("found_flag", "flag_dropped"))
    # a wider, reordered event list: bit i is events[i]; unread events change nothing
    t = minterm_table(flag_return, ("spotted_enemy", "on_base", "found_flag", "flag_dropped"))
    assert t.shape == (3, 16)
    assert t[0].tolist() == [0, 0, 0, 0, 1, 1, 1, 1] * 2
    assert t[1, 0b0010] == 2 and t[1, 0b1000] == 0 and t[1, 0b0001] == 1


def test_relevant_drops_exactly_the_events_no_successor_depends_on():
    # Automaton.alphabet already reads only the events that matter, so canonical() never
    # reaches the dropping branch today; _relevant is its own guarantee, tested on its own.
    import numpy as np

    from clare.automata.canonical import _relevant

    m = np.arange(8)
    row = (m & 1) ^ ((m >> 2) & 1)  # depends on p (bit 0) and r (bit 2), not on q (bit 1)
    full = np.stack([row, 1 - row, np.zeros(8, dtype=np.int64)])
    table, events = _relevant(full, ("p", "q", "r"))
    assert events == ("p", "r")
    assert table.tolist() == [[0, 1, 1, 0], [1, 0, 0, 1], [0, 0, 0, 0]]
    same, kept = _relevant(full[:, :4], ("p", "q"))  # r false: q still changes nothing
    assert kept == ("p",) and same.tolist() == [[0, 1], [1, 0], [0, 0]]
    whole, every = _relevant(table, ("p", "r"))  # nothing to drop: returned as it is
    assert every == ("p", "r") and whole is table
