"""Exhaustive bounded check: finds exactly the shortest counterexamples a brute force finds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.errors import LimitExceeded
from clare.verify import exhaustive
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL

from .conftest import brute_force_shortest, draw_one_fault


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_exhaustive_finds_the_brute_force_shortest_counterexample(data):
    a, sut = draw_one_fault(data)
    cex = exhaustive.counterexample(Pair(a, sut), 4)
    expected = brute_force_shortest(a, sut.table, 4)
    assert (cex is None) == (expected is None)
    if cex is not None:
        assert cex.step == expected
        assert len(cex.word) == cex.step


def test_exhaustive_passes_a_correct_system_and_counts_every_word(flag_return_automaton):
    a = flag_return_automaton
    verdict = exhaustive.check(Pair(a, DFASUL(a)), 3)
    assert verdict.passed
    starts = len(a.states) + 1
    assert verdict.counts["words"] == starts * (1 + 6 + 36 + 216)
    assert verdict.counts["steps"] == starts * (6 + 36 + 216)


def test_exhaustive_returns_the_lexicographically_least_shortest_word(flag_return_automaton):
    a = flag_return_automaton
    # two faults at depth 2 from the initial state; classes are ordered by smallest minterm
    sut = DFASUL(a, corrupt={("navigate_home", 4): "navigate_home",
                             ("navigate_home", 2): "explore"})
    cex = exhaustive.counterexample(Pair(a, sut), 3)
    assert cex.step == 2
    assert cex.word == (frozenset({"found_flag"}), frozenset({"on_base"}))


def test_exhaustive_refuses_a_search_beyond_its_limit(flag_return_automaton):
    a = flag_return_automaton
    with pytest.raises(LimitExceeded, match="depth 9"):
        exhaustive.check(Pair(a, DFASUL(a)), 9, max_words=10_000)


def test_num_words_counts_the_prefix_tree():
    assert exhaustive.num_words(3, 2) == 1 + 3 + 9
    assert np.isclose(exhaustive.num_words(6, 6), sum(6**d for d in range(7)))
