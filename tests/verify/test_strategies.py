"""The public hypothesis strategies produce what they promise."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.verify import strategies as cst


@settings(max_examples=50, deadline=None)
@given(cst.automata(max_states=4, max_events=3, descriptions=None))
def test_random_automata_are_valid_deterministic_automata(a):
    table = a.table  # lowering checks that exactly one edge fires for every event vector
    assert table.shape == (a.num_states, a.alphabet.size)
    assert ((0 <= table) & (table < a.num_states)).all()


@settings(max_examples=40, deadline=None)
@given(cst.tasks(), st.data())
def test_random_task_files_compile_to_the_automaton_they_describe(pair, data):
    from clare.dsl import check_text

    text, a = pair
    result = check_text(text)
    assert result.ok, [d.message for d in result.diagnostics]
    word = data.draw(cst.words(a, max_length=6))
    assert result.automaton.names(result.automaton.run(word)) == a.names(a.run(word))


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_walks_take_only_transitions_of_the_automaton(data):
    a = data.draw(cst.automata(max_states=4, max_events=3, descriptions=None))
    word = data.draw(cst.walks(a, max_length=12, events=a.events + ("other",)))
    assert 1 <= len(word) <= 12
    assert all(set(step) <= set(a.events) | {"other"} for step in word)
    a.run([step - {"other"} for step in word])  # every step is a valid event set


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_event_strategies_have_the_automatons_shape(data):
    a = data.draw(cst.automata(max_states=4, max_events=3, descriptions=None))
    v = data.draw(cst.event_vectors(a))
    assert v.dtype == bool and v.shape == (len(a.events),)
    assert data.draw(cst.event_sets(a)) <= set(a.events)
    assert data.draw(cst.class_steps(a)) in a.alphabet.representatives
    assert all(len(w) <= 3 for w in [data.draw(cst.words(a, max_length=3, by_class=True))])


def test_walks_cover_every_reachable_transition_of_a_thesis_task(flag_return_automaton):
    a = flag_return_automaton
    seen = set()

    @settings(max_examples=150, deadline=None, database=None)
    @given(cst.walks(a, max_length=10))
    def collect(word):
        path = a.run(word)
        seen.update(zip(path[:-1], a.classify(a.vectors(word)).tolist(), strict=True))

    collect()
    assert len(seen) == a.num_states * a.alphabet.size
    assert np.asarray(a.table).size == len(seen)


def _least_used_order_holds(a, word) -> bool:
    """Along the walk's own path, every step takes a transition of the state it is in that the
    walk had used least among that state's transitions (to distinct targets)."""
    table = np.asarray(a.table)
    path = a.run(word)
    used: dict[tuple[int, int], int] = {}
    for q, t in zip(path[:-1], path[1:], strict=True):
        counts = [used.get((q, u), 0) for u in sorted(set(table[q].tolist()))]
        if used.get((q, t), 0) != min(counts):
            return False
        used[(q, t)] = used.get((q, t), 0) + 1
    return True


@settings(max_examples=200, deadline=None, database=None, derandomize=True)
@given(st.data())
def test_walks_take_a_least_used_transition_of_the_state_they_are_in(data):
    a = data.draw(cst.automata(max_states=4, max_events=2, descriptions=None))
    word = data.draw(cst.walks(a, max_length=12))
    assert _least_used_order_holds(a, word)


def test_walks_on_a_thesis_task_follow_the_least_used_order_and_leave_the_start(
        flag_return_automaton):
    a = flag_return_automaton

    @settings(max_examples=60, deadline=None, database=None, derandomize=True)
    @given(cst.walks(a, min_length=6, max_length=10))
    def check(word):
        assert _least_used_order_holds(a, word)
        # from explore, found_flag (the transition not used yet) is taken on the second step
        # at the latest, so every walk of 6 steps gets past the start state
        assert set(a.run(word)) - {a.initial}

    check()
