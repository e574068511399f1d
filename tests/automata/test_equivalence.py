import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.automata import guards as g
from clare.automata.automaton import Automaton, Edge, State
from clare.automata.equivalence import (
    find_counterexample,
    find_counterexample_tables,
    find_inclusion_counterexample,
    product_search,
)
from clare.automata.minimize import minimize_table
from clare.automata.strategies import automata
from clare.automata.table import Table

from .helpers import all_steps, first_distinguishing_word, output, run

OBSERVE = st.sampled_from(("labels", "acceptance"))
SMALL = automata(max_states=3, events=("a", "b"))
SMALL_C = automata(max_states=3, events=("b", "c"))


@settings(max_examples=60, deadline=None)
@given(SMALL, st.one_of(SMALL, SMALL_C), OBSERVE)
def test_equiv_agrees_with_brute_force(a, b, observe):
    # A shortest distinguishing word of two automata with n1 + n2 states has length at most
    # n1 + n2 - 2, so enumerating words up to that length decides equivalence.
    bound = a.num_states + b.num_states - 2
    expected = first_distinguishing_word(a, b, observe, bound)
    got = find_counterexample(a, b, observe)
    assert got == expected  # same word: shortest, then least in minterm order


@settings(max_examples=50, deadline=None)
@given(automata(max_states=5), automata(max_states=5), OBSERVE)
def test_counterexample_really_distinguishes(a, b, observe):
    word = find_counterexample(a, b, observe)
    if word is None:
        assert find_counterexample(b, a, observe) is None
        return
    assert output(a, run(a, word)[-1], observe) != output(b, run(b, word)[-1], observe)
    # No prefix distinguishes (it would be a shorter counterexample).
    for i in range(len(word)):
        assert output(a, run(a, word[:i])[-1], observe) == output(b, run(b, word[:i])[-1], observe)
    assert find_counterexample(a, b, observe) == word  # deterministic


@settings(max_examples=50, deadline=None)
@given(automata(max_states=2, events=("a", "b")), automata(max_states=3, events=("a", "b")))
def test_inclusion_agrees_with_brute_force(a, b):
    # A shortest word in L(a) but not in L(b) has length below |Qa| * |Qb|.
    expected = None
    steps = all_steps(a.events)
    for n in range(a.num_states * b.num_states):
        for w in itertools.product(steps, repeat=n):
            if a.states[run(a, w)[-1]].accepting and not b.states[run(b, w)[-1]].accepting:
                expected = list(w)
                break
        if expected is not None:
            break
    assert find_inclusion_counterexample(a, b) == expected


def test_alphabets_joined_by_event_name(flag_return):
    # The same task declaring its events in another order, with an extra event it never reads.
    a = flag_return
    events = ("extra", "on_base", "flag_dropped", "found_flag")
    b = Automaton(events, a.states, a.initial, a.edges)
    assert find_counterexample(a, b) is None
    # Acceptance only: descriptions may differ.
    states = tuple(State(s.name, s.description.upper(), s.accepting) for s in a.states)
    c = Automaton(a.events, states, a.initial, a.edges)
    assert find_counterexample(a, c, "acceptance") is None
    assert find_counterexample(a, c, "labels") == []


def test_counterexample_on_thesis_task(flag_return):
    a = flag_return
    # Forget that dropping the flag sends the team back to explore.
    edges = list(a.edges)
    edges[1] = (Edge(g.Has("on_base"), 2), Edge(g.NotHas("on_base"), 1))
    b = Automaton(a.events, a.states, a.initial, tuple(edges))
    assert find_counterexample(a, b) == [
        frozenset({"found_flag"}),
        frozenset({"flag_dropped"}),
    ]


def test_table_search_uses_a_hash_set_for_large_products(monkeypatch):
    import clare.automata.equivalence as eq

    rng = np.random.default_rng(7)
    n, k = 500, 3
    t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 2, n))
    m, _ = minimize_table(t)
    for bitmap in (eq.BITMAP_PAIRS, 0):
        monkeypatch.setattr(eq, "BITMAP_PAIRS", bitmap)
        assert find_counterexample_tables(t, m) is None
        flipped = Table(m.delta, m.initial, 1 - m.outputs)
        assert find_counterexample_tables(t, flipped) == []
        # Change one transition deep inside: the found word must really distinguish.
        delta = m.delta.copy()
        delta[m.num_states // 2, 1] = (delta[m.num_states // 2, 1] + 1) % m.num_states
        other = Table(delta, m.initial, m.outputs)
        word = product_search(t, other, lambda p, q, o=other: t.outputs[p] != o.outputs[q])
        if word is not None:
            assert t.outputs[t.run(word)[-1]] != other.outputs[other.run(word)[-1]]


def test_table_search_on_deep_tables_falls_back_to_hopcroft():
    # A 300-state chain: deeper than the BFS's first 64 levels, so equivalence is decided by
    # Hopcroft on the disjoint union, and a difference deep down is still found, shortest.
    n = 300
    delta = np.zeros((n, 2), dtype=np.int64)
    delta[:, 0] = np.minimum(np.arange(n) + 1, n - 1)
    out = np.zeros(n, dtype=np.int64)
    out[-1] = 1
    t = Table(delta, 0, out)
    perm = np.random.default_rng(0).permutation(n)
    new_of = np.empty_like(perm)
    new_of[perm] = np.arange(n)
    s = Table(new_of[delta[perm]], int(new_of[0]), out[perm])
    assert find_counterexample_tables(t, s) is None
    flipped = s.outputs.copy()
    flipped[new_of[200]] ^= 1
    word = find_counterexample_tables(t, Table(s.delta, s.initial, flipped))
    assert word == [0] * 200


NARROW_MODES = ((0, 4096), (1, 1), (2, 3), (32, 4096), (10**9, 2), (10**9, 10**9))


def _with_narrow(narrow: int, batch: int, fn):
    import clare.automata.equivalence as eq

    old = eq.NARROW, eq.NARROW_BATCH
    eq.NARROW, eq.NARROW_BATCH = narrow, batch
    try:
        return fn()
    finally:
        eq.NARROW, eq.NARROW_BATCH = old


# every pair in all six modes: 80 pairs (3-state automata over 2-3 events) cover both
# observations, equal and unequal pairs, and shared and disjoint events many times over
@settings(max_examples=80, deadline=None)
@given(SMALL, st.one_of(SMALL, SMALL_C), OBSERVE)
def test_equiv_agrees_with_brute_force_in_every_search_mode(a, b, observe):
    bound = a.num_states + b.num_states - 2
    expected = first_distinguishing_word(a, b, observe, bound)
    for mode in NARROW_MODES:
        assert _with_narrow(*mode, lambda: find_counterexample(a, b, observe)) == expected, mode


def _chain(n: int, k: int = 2) -> Table:
    delta = np.zeros((n, k), dtype=np.int64)
    delta[:, 0] = np.minimum(np.arange(n) + 1, n - 1)
    out = np.zeros(n, dtype=np.int64)
    out[-1] = 1
    return Table(delta, 0, out)


def test_deep_counterexamples_in_every_search_mode():
    # A chain against a shuffled copy with one flipped state at depth d: the word is 0^d,
    # whatever the level cap (64) and the narrow phase's batching.
    n = 150
    t = _chain(n, 3)
    perm = np.random.default_rng(1).permutation(n)
    new_of = np.empty_like(perm)
    new_of[perm] = np.arange(n)
    s = Table(new_of[t.delta[perm]], int(new_of[0]), t.outputs[perm])
    for depth in (1, 10, 63, 64, 65, 149):
        flipped = s.outputs.copy()
        flipped[new_of[depth]] ^= 1
        other = Table(s.delta, s.initial, flipped)
        for mode in NARROW_MODES:
            word = _with_narrow(*mode, lambda o=other: find_counterexample_tables(t, o))
            assert word == [0] * depth, (depth, mode)
        assert _with_narrow(2, 3, lambda: find_counterexample_tables(t, s)) is None


def test_search_modes_agree_on_random_tables_with_narrow_and_wide_levels():
    rng = np.random.default_rng(3)
    for n, k in [(40, 2), (300, 3), (1000, 2)]:
        delta = rng.integers(0, n, (n, k))
        delta[: n // 2, 0] = np.arange(1, n // 2 + 1)  # a chain: narrow levels first
        t = Table(delta, 0, rng.integers(0, 2, n))
        other_delta = delta.copy()
        other_delta[rng.integers(0, n), 1] = rng.integers(0, n)
        o = Table(other_delta, 0, t.outputs)

        def differ(p, q, o=o, t=t):
            return t.outputs[p] != o.outputs[q]

        words = {mode: _with_narrow(*mode, lambda t=t, o=o: product_search(t, o, differ))
                 for mode in NARROW_MODES}
        assert len(set(map(repr, words.values()))) == 1, words
        word = words[NARROW_MODES[0]]
        if word is not None:
            assert t.outputs[t.run(word)[-1]] != o.outputs[o.run(word)[-1]]


def _reads(events: tuple[str, ...]) -> Automaton:
    """Two states; the initial one moves to the accepting one when every event is true."""
    return Automaton(events, (State("wait", "Wait."), State("done", "Done.", accepting=True)),
                     0, ((Edge(g.AllOf(tuple(g.Has(e) for e in events)), 1),
                          Edge(g.Not(g.AllOf(tuple(g.Has(e) for e in events))), 0)),
                         (Edge(g.TRUE, 1),)))


def test_too_many_joint_events_is_a_limit_error_naming_the_count():
    import pytest

    from clare.automata.equivalence import MAX_JOINT_EVENTS
    from clare.errors import LimitExceeded

    a = _reads(tuple(f"a{i}" for i in range(12)))
    b = _reads(tuple(f"b{i}" for i in range(11)))  # 23 distinct events together
    with pytest.raises(LimitExceeded, match=f"read 23 distinct events.*at most {MAX_JOINT_EVENTS}"):
        find_counterexample(a, b)
    c = _reads(tuple(f"b{i}" for i in range(10)))  # 22 together: at the limit, allowed
    assert find_counterexample(a, c) is not None


def test_joint_symbols_are_ordered_by_smallest_minterm_and_name_their_true_events():
    from clare.automata.equivalence import joint_symbols

    a, b = _reads(("x",)), _reads(("y",))
    ca, cb, steps = joint_symbols(a, b)
    # Union sorted by name (x, y): minterms 0, 1 (x), 2 (y), 3 (x and y) are all distinct.
    assert steps == [frozenset(), frozenset({"x"}), frozenset({"y"}), frozenset({"x", "y"})]
    # Each joint symbol's classes are the classes of its step in a and in b.
    assert ca.tolist() == [a.classify(a.vectors([s & {"x"}]))[0] for s in steps]
    assert cb.tolist() == [b.classify(b.vectors([s & {"y"}]))[0] for s in steps]
    # The same automaton twice: one joint symbol per class.
    ca, cb, steps = joint_symbols(a, a)
    assert ca.tolist() == cb.tolist() and len(steps) == a.alphabet.size


@settings(max_examples=60, deadline=None)
@given(SMALL, st.one_of(SMALL, SMALL_C), OBSERVE)
def test_equivalent_and_included_say_whether_there_is_no_counterexample(a, b, observe):
    from clare.automata.equivalence import equivalent, included

    assert equivalent(a, b, observe) == (find_counterexample(a, b, observe) is None)
    assert included(a, b, observe) == (find_inclusion_counterexample(a, b, observe) is None)
    assert equivalent(a, a, observe) and included(a, a, observe)


def test_inclusion_under_labels_also_compares_descriptions(flag_return):
    from clare.automata.equivalence import equivalent, included

    a = flag_return
    # Same language, another description in the initial state: included under acceptance, not
    # under labels (the empty word already differs).
    states = (State("explore", "Look around."),) + a.states[1:]
    b = Automaton(a.events, states, a.initial, a.edges)
    assert find_inclusion_counterexample(a, b) is None
    assert find_inclusion_counterexample(a, b, "labels") == []
    assert not included(a, b, "labels") and included(a, b)
    # b accepts everything a does and more (the base is reached without the flag): a is
    # included in b, not b in a; labels compare descriptions too, so both differ there.
    edges = list(a.edges)
    edges[0] = (Edge(g.Has("found_flag"), 1), Edge(g.AllOf((g.NotHas("found_flag"),
                                                              g.Has("on_base"))), 2),
                Edge(g.AllOf((g.NotHas("found_flag"), g.NotHas("on_base"))), 0))
    c = Automaton(a.events, a.states, a.initial, tuple(edges))
    assert included(a, c) and not included(c, a)
    assert find_inclusion_counterexample(c, a) == [frozenset({"on_base"})]
    assert find_inclusion_counterexample(a, c, "labels") == [frozenset({"on_base"})]
    assert not equivalent(a, c, "acceptance")


def test_tables_over_different_symbols_are_rejected():
    import pytest

    t2 = Table(np.zeros((2, 2), dtype=np.int64), 0, np.zeros(2, dtype=np.int64))
    t3 = Table(np.zeros((2, 3), dtype=np.int64), 0, np.zeros(2, dtype=np.int64))
    with pytest.raises(ValueError, match="same symbols"):
        product_search(t2, t3, lambda p, q: p != q)
    with pytest.raises(ValueError, match="same symbols"):
        find_counterexample_tables(t2, t3)


def test_product_search_gives_up_exactly_past_its_level_cap():
    import pytest

    from clare.automata.equivalence import _GaveUp

    t = _chain(40, 2)
    for mode in NARROW_MODES:
        for depth in (1, 5, 6, 39):
            flipped = t.outputs.copy()
            flipped[depth] ^= 1
            o = Table(t.delta, t.initial, flipped)

            def differ(p, q, o=o):
                return t.outputs[p] != o.outputs[q]

            if depth <= 5:
                word = _with_narrow(*mode, lambda o=o, d=differ: product_search(t, o, d, 5))
                assert word == [0] * depth, (mode, depth)
            else:
                with pytest.raises(_GaveUp):
                    _with_narrow(*mode, lambda o=o, d=differ: product_search(t, o, d, 5))
            assert _with_narrow(*mode, lambda o=o, d=differ: product_search(t, o, d)) == (
                [0] * depth)


def test_hash_set_of_visited_pairs_agrees_with_the_bitmap_on_wide_levels(monkeypatch):
    # Levels of thousands of pairs: the hash set merges its recent additions into the sorted
    # array on the way; the words must be the ones the bitmap gives.
    import clare.automata.equivalence as eq

    rng = np.random.default_rng(9)
    n, k = 3000, 4
    t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 2, n))
    others = []
    for _ in range(3):
        delta = t.delta.copy()
        delta[rng.integers(0, n, 5), rng.integers(0, k, 5)] = rng.integers(0, n, 5)
        others.append(Table(delta, 0, t.outputs))
    others.append(Table(t.delta, 0, 1 - t.outputs))
    words = {}
    bitmap_size = eq.BITMAP_PAIRS
    for bitmap in (bitmap_size, 0):
        monkeypatch.setattr(eq, "BITMAP_PAIRS", bitmap)
        words[bitmap] = [product_search(t, o, lambda p, q, o=o: t.outputs[p] != o.outputs[q])
                         for o in others]
    assert words[0] == words[bitmap_size]
    assert words[0][-1] == [] and None not in words[0]
    for o, w in zip(others, words[0], strict=True):
        if w is not None:
            assert t.outputs[t.run(w)[-1]] != o.outputs[o.run(w)[-1]]


def test_hash_set_merges_earlier_levels_before_a_wide_one(monkeypatch):
    # 17 symbols: levels of 1, 17 and 289 pairs stay in the set of recent additions, then a
    # level of 289 * 17 > 4096 candidate pairs merges them into the sorted array first.
    import clare.automata.equivalence as eq

    rng = np.random.default_rng(12)
    n, k = 2000, 17
    t = Table(rng.integers(0, n, (n, k)), 0, rng.integers(0, 2, n))
    delta = t.delta.copy()
    delta[rng.integers(0, n, 3), rng.integers(0, k, 3)] = rng.integers(0, n, 3)
    others = [Table(delta, 0, t.outputs), Table(t.delta, 0, t.outputs)]
    words = {}
    bitmap_size = eq.BITMAP_PAIRS
    for bitmap in (bitmap_size, 0):
        monkeypatch.setattr(eq, "BITMAP_PAIRS", bitmap)
        words[bitmap] = [product_search(t, o, lambda p, q, o=o: t.outputs[p] != o.outputs[q])
                         for o in others]
    assert words[0] == words[bitmap_size]
    assert words[0][1] is None  # the same table: no word, every pair visited once
