"""The closure check (clare.verify.closure) on finite systems whose steps snap: exact DFA systems,
with and without planted faults, and the law that ties it to a brute-force search."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.errors import VerificationError
from clare.verify import closure, exhaustive
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL

from .conftest import brute_force_shortest, draw_one_fault


class SnappedDFA(DFASUL):
    """A DFA system that declares itself snapped: its hidden states are the state indices, all
    canonical. ``vector_fault`` (state, true events, target) redirects one event *vector*, not
    a class: a fault that only unread events reveal."""

    step_snap = True
    takes_sentences = False

    def __init__(self, automaton, vector_fault=None, leak=False, **kw):  # noqa: ANN001
        super().__init__(automaton, **kw)
        self.vector_fault = vector_fault
        self.leak = leak

    def step(self, h, events):  # noqa: ANN001
        out = super().step(h, events)
        if self.vector_fault is not None:
            state, names, target = self.vector_fault
            v = np.array([e in names for e in self.events])
            hit = (h == self.automaton.state_index(state)) & (events == v).all(1)
            out = np.where(hit, self.automaton.state_index(target), out)
        if self.leak:  # a hidden state off the canonical set, with the right output
            out = out + 0.5
        return out

    def output(self, h):  # noqa: ANN001
        return np.floor(np.asarray(h)).astype(np.int64)

    def canonical_states(self):  # noqa: ANN201
        return self.labels, np.arange(len(self.labels))

    def canonical_index(self, h):  # noqa: ANN001, ANN201
        h = np.asarray(h)
        return np.where(h == np.floor(h), h, -1).astype(np.int64)


def _snapped(a, sut: DFASUL) -> SnappedDFA:  # noqa: ANN001
    out = SnappedDFA(a)
    out.table = sut.table  # the drawn fault, if any
    return out


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_closure_fails_exactly_when_a_reachable_transition_is_wrong(data):
    """Law: on a finite system, closure's verdict is a brute-force search's to depth K (K
    states: a first wrong transition is reachable within K steps), and its counterexample is
    a shortest one."""
    a, faulty = draw_one_fault(data)
    verdict = closure.check(Pair(a, _snapped(a, faulty)))
    expected = brute_force_shortest(a, faulty.table, a.num_states)
    assert verdict.passed == (expected is None)
    if not verdict.passed:
        assert verdict.counterexample.step == expected
        assert verdict.counterexample.confirmed


def test_closure_passes_the_exact_system_and_says_what_it_reached(flag_return_automaton):
    a = flag_return_automaton
    verdict = closure.check(Pair(a, SnappedDFA(a)))
    assert verdict.passed
    assert verdict.counts["vectors"] == 2 ** len(a.events)
    assert verdict.counts["reached"] == sorted(s.name for s in a.states)
    assert verdict.counts["per_start"] == [{"start": None, "passed": True, "step": None}]
    assert "every word of every length" in verdict.statement


def test_closure_finds_a_fault_only_an_unread_event_shows(flag_return_automaton):
    """navigate_home does not read spotted_enemy; a tracker that leaves it when the enemy is
    seen while the flag is still in sight is wrong on a vector no class representative has,
    so the class-level exhaustive check passes to depth 6 and closure does not."""
    a = flag_return_automaton
    sut = SnappedDFA(a, vector_fault=("navigate_home", {"found_flag", "spotted_enemy"},
                                      "explore"))
    assert exhaustive.check(Pair(a, sut), 6).passed
    verdict = closure.check(Pair(a, sut))
    cex = verdict.counterexample
    assert cex is not None and cex.confirmed and cex.step == 2
    assert cex.word[-1] == frozenset({"found_flag", "spotted_enemy"})
    assert (cex.expected, cex.got) == ("navigate_home", "explore")
    assert verdict.counts["per_start"] == [{"start": None, "passed": False, "step": 2}]


def test_closure_refuses_a_system_that_does_not_snap(flag_return_automaton):
    a = flag_return_automaton
    with pytest.raises(VerificationError, match="snap"):
        closure.check(Pair(a, DFASUL(a)))
    assert not closure.applies(Pair(a, DFASUL(a)))
    with pytest.raises(VerificationError, match="canonical"):
        closure.check(Pair(a, SnappedDFA(a, leak=True)))
