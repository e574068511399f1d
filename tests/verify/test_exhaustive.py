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


# -- what a verdict records, exactly (mutation survivors of clare.verify.exhaustive) -----------


def test_exhaustive_verdict_records_parameters_counts_and_statement(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    starts = [None, Start("explore")]
    v = exhaustive.check(pair, 2, starts)
    c = pair.num_classes
    assert v.method == "exhaustive" and v.passed
    assert v.parameters == {"depth": 2, "classes": c,
                            "starts": [None, {"state": "explore", "sentence": None}]}
    assert {k: v.counts[k] for k in ("words", "steps", "unconfirmed", "starts")} == {
        "words": 2 * (1 + c + c * c), "steps": 2 * (c + c * c), "unconfirmed": 0, "starts": 2}
    assert v.counts["per_start"] == [
        {"start": None, "passed": True, "step": None},
        {"start": {"state": "explore", "sentence": None}, "passed": True, "step": None}]
    assert v.counts["seconds"] >= 0
    assert v.statement == (f"every word of length <= 2 over the {c} alphabet classes, from 2 "
                           "start(s), is decoded as the spec's state at every step")


def test_exhaustive_default_starts_are_the_pairs_and_depth_zero_checks_the_start_alone(
        flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    v = exhaustive.check(pair, 0)
    assert v.counts["words"] == len(pair.starts()) and v.counts["steps"] == 0
    assert v.parameters["starts"] == [None if s is None else s.to_dict() for s in pair.starts()]


def test_exhaustive_reports_the_shortest_over_starts_and_each_starts_step(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    # wrong only from navigate_home on {flag_dropped}: one step from there, two from the start
    sut = DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"})
    v = exhaustive.check(Pair(a, sut), 3, [None, Start("navigate_home")])
    assert [r["step"] for r in v.counts["per_start"]] == [2, 1]
    assert [r["passed"] for r in v.counts["per_start"]] == [False, False]
    assert v.counterexample.step == 1 and v.counterexample.start == Start("navigate_home")
    assert v.counterexample.method == "exhaustive" and not v.passed
    # a later, longer counterexample of another start does not replace the shorter one
    v2 = exhaustive.check(Pair(a, sut), 3, [Start("navigate_home"), None])
    assert v2.counterexample.step == 1
    assert exhaustive.counterexample(Pair(a, sut), 3, Start("navigate_home")).step == 1
    assert exhaustive.counterexample(Pair(a, sut), 1) is None  # too shallow from the start


def test_exhaustive_limit_error_says_how_big_and_how_to_fix_it(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    c = pair.num_classes
    with pytest.raises(LimitExceeded) as e:
        exhaustive.check(pair, 4, [None], max_words=exhaustive.num_words(c, 4) - 1)
    assert str(e.value).startswith(
        f"an exhaustive check to depth 4 over {c} classes from 1 starts visits "
        f"{exhaustive.num_words(c, 4)} words (limit {exhaustive.num_words(c, 4) - 1})")
    assert e.value.hint == "lower --depth, or rely on the statistical check for longer words"
    # exactly at the limit it runs
    assert exhaustive.check(pair, 4, [None], max_words=exhaustive.num_words(c, 4)).passed
    assert exhaustive.MAX_WORDS == 20_000_000


def test_digits_are_the_base_c_expansion_most_significant_first():
    assert exhaustive._digits(0, 3, 0).tolist() == []
    assert exhaustive._digits(5, 3, 2).tolist() == [1, 2]
    assert exhaustive._digits(5, 3, 4).tolist() == [0, 0, 1, 2]
    assert exhaustive._digits(7, 2, 3).tolist() == [1, 1, 1]
    assert exhaustive.num_words(4, 0) == 1


def test_exhaustive_of_an_exact_system_from_another_state_has_no_candidate_at_all(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    v = exhaustive.check(Pair(a, DFASUL(a)), 2, [Start("navigate_home")])
    assert v.passed and v.counts["unconfirmed"] == 0
    assert isinstance(v.counts["seconds"], float)


def test_exhaustive_keeps_the_first_start_of_equally_short_counterexamples(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    sut = DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"})
    # None and Start("explore") both start in explore: equal steps, the first start is reported
    v = exhaustive.check(Pair(a, sut), 3, [None, Start("explore")])
    assert [r["step"] for r in v.counts["per_start"]] == [2, 2]
    assert v.counterexample.start is None


class _BatchedOnlyFault(DFASUL):
    """Wrong in navigate_home only when run in a batch: every candidate fails to confirm."""

    def output(self, h):
        out = super().output(h)
        if len(h) > 1:
            home = self.automaton.state_index("navigate_home")
            out = np.where(np.asarray(h) == home, (out + 1) % len(self.labels), out)
        return out


def test_exhaustive_counts_the_candidates_that_do_not_confirm(flag_return_automaton):
    a = flag_return_automaton
    v = exhaustive.check(Pair(a, _BatchedOnlyFault(a)), 2, [None])
    assert v.passed  # nothing confirmed when re-run alone
    # every node of levels 1..2 whose spec state is navigate_home was a candidate, once
    table = np.asarray(a.table)
    home = a.state_index("navigate_home")
    level, nodes = [a.initial], 0
    for _ in range(2):
        level = [int(table[q, c]) for q in level for c in range(a.alphabet.size)]
        nodes += sum(q == home for q in level)
    assert nodes > 0 and v.counts["unconfirmed"] == nodes
